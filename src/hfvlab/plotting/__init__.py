"""Figures as functions of results (one style module; never ``plt.show()``)."""
