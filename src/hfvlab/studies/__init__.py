"""Studies beyond the paper: the robustness study (margins against delay, actuators and noise)."""
