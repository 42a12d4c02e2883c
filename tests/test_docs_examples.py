"""Every fenced example of README.md and docs/*.md, run and compared with what it shows.

How a Markdown file's fenced blocks are read:

- A shell block (```` ``` ````, ```` ```console ````, ```` ```bash ```` ...) with ``$ COMMAND`` lines: each command
  runs in-process (``hfvlab`` through :func:`hfvlab.cli.main`, ``python SCRIPT`` and ``python -c CODE`` through the
  interpreter, ``cat FILE``), and the lines after it up to the next ``$`` are its output, compared by
  :func:`match_lines`. The compared output is standard output followed by the ``hfvlab: error: ...`` lines of
  standard error (announcements and progress on standard error are not shown in the docs); a shown error means exit
  status 2, none means 0. ``> FILE`` writes standard output to FILE, ``A && B`` runs B after A succeeded,
  ``NAME=VALUE`` in front of a command sets it for the command (``PYTHONPATH`` puts its folders on ``sys.path``).
  A command that names a ``.toml`` file no earlier example wrote, followed by a comment such as
  ``# [gains.Q] kapa = 10``, reads that comment as the file's contents.
- A shell block without ``$`` lists commands to type: each runs and must exit with status 0; nothing is compared.
- A ```` ```python ```` block runs as a script of the working folder (on ``sys.path``) in a fresh namespace, one
  top-level statement at a time. A comment
  ``# -> TEXT`` on a statement's line, or lines ``# -> TEXT`` after it, give what that statement prints, compared
  by :func:`match_lines`; prints without such a comment are not compared. A block of ``>>>`` lines is a doctest:
  each expression's ``repr`` or printout is compared with the lines under it.
- A ```` ```toml ```` or ```` ```python ```` block whose first line is ``# PATH`` (``# PATH: what it is``) is a
  file: it is written before any block of its Markdown file runs (``# PATH, continued`` appends to it); when PATH is
  a file of the repository, its TOML is compared with the committed file's.

Output comparison (:func:`match_lines`): blank lines are skipped and whitespace runs count as one space (none inside
brackets); a shown line ``...`` stands for any number of lines, and ``...`` inside a line for any text; a number
matches when it is within half a unit of its last shown digit or, when it has a decimal point or an exponent,
``RTOL`` of its value (``1533.58...``: the shown digits are a truncation; an integer is a count, compared exactly);
the time after ``in`` and before ``s wall`` is the machine's and is not compared; every other text is compared
literally. ``/tmp/`` in commands, code and outputs stands for a folder of the test (each Markdown file has its own,
holding a link ``examples`` to the repository's ``examples/``), which is the working folder of every example.

A block may be preceded, on the lines right before its fence, by an HTML comment:

- ``<!-- not run by the tests: REASON -->``: the block is not run; REASON says why, and what checks it instead.
- ``<!-- doc-test`` with lines ``after: COMMAND`` (run first the block of the same file holding ``$ COMMAND...``),
  ``output of: COMMAND`` (the block is COMMAND's output), ``excerpt: WHAT`` (the shown output is some of the printed
  lines, in order), ``paraphrased output: STATEMENT`` (the comment on the python STATEMENT paraphrases what it prints:
  its numbers and names appear in the printout, in order), ``plan fragment: JSON`` (the TOML block completes the
  campaign plan JSON, which must load) or ``run: COMMAND`` (COMMAND must succeed after the block is written as the
  file its first line names) ``-->``.

Every block is run by one of these rules or marked; :func:`test_every_block_is_run_or_marked` says which ones are
neither.
"""

from __future__ import annotations

import ast
import contextlib
import io
import json
import os
import re
import runpy
import shlex
import sys
import tokenize
import tomllib
from dataclasses import dataclass, field
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
DOCS = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]
RTOL = 1e-6
"""Relative tolerance of a shown number with a decimal point or an exponent, besides half a unit in its last shown
digit: what floating-point rounding may change in a number printed with all its digits."""

SHELL_LANGS = {"", "bash", "sh", "console", "shell", "text"}
NOT_RUN = "not run by the tests:"
DIRECTIVES = {"after", "output of", "plan fragment", "run", "excerpt", "paraphrased output"}


# --------------------------------------------------------------------------------------------- reading the docs
@dataclass
class Block:
    doc: str  # the Markdown file, relative to the repository
    line: int  # the line of the opening fence (1-based)
    lang: str
    body: list[str]
    marker: str | None  # the text of the HTML comment right before the fence
    directives: dict[str, list[str]] = field(default_factory=dict)

    @property
    def id(self) -> str:
        return f"{self.doc}:{self.line}"

    @property
    def not_run_reason(self) -> str | None:
        if self.marker is not None and self.marker.startswith(NOT_RUN):
            return self.marker[len(NOT_RUN) :].strip()
        return None

    @property
    def commands(self) -> list[str]:
        return [ln[2:] for ln in self.body if ln.startswith("$ ")]

    @property
    def file_path(self) -> tuple[str, bool] | None:
        """(PATH, appended) of a file block: its first line is ``# PATH`` or ``# PATH: ...`` or ``# PATH, continued``."""
        if self.lang not in ("toml", "python") or not self.body:
            return None
        m = re.fullmatch(r"#\s+(\S+?\.(?:toml|py))(, continued|:.*)?", self.body[0].strip())
        if m is None:
            return None
        return m.group(1), m.group(2) == ", continued"

    @property
    def kind(self) -> str | None:
        if self.not_run_reason is not None:
            return "not run"
        if "output of" in self.directives:
            return "output"
        if "plan fragment" in self.directives:
            return "plan fragment"
        if self.file_path is not None:
            return "file"
        if self.lang == "python":
            return "doctest" if any(ln.startswith(">>> ") for ln in self.body) else "python"
        if self.lang in SHELL_LANGS and self.commands:
            return "shell"
        if self.lang in ("bash", "sh") and self.body:
            return "commands"
        return None


def _marker_before(lines: list[str], i: int) -> str | None:
    """The HTML comment that ends on line ``i - 1`` (0-based ``i`` is the fence), as one string."""
    j = i - 1
    if j < 0 or not lines[j].strip().endswith("-->"):
        return None
    k = j
    while k >= 0 and "<!--" not in lines[k]:
        k -= 1
    if k < 0:
        return None
    text = "\n".join(ln.strip() for ln in lines[k : j + 1])
    return text[text.index("<!--") + 4 : text.rindex("-->")].strip()


def read_blocks(path: Path) -> list[Block]:
    lines = path.read_text().split("\n")
    doc = str(path.relative_to(ROOT))
    blocks = []
    i = 0
    while i < len(lines):
        m = re.match(r"^(\s*)```(\S*)\s*$", lines[i])
        if not m:
            i += 1
            continue
        indent, lang = len(m.group(1)), m.group(2)
        j = i + 1
        while not re.match(r"^\s*```\s*$", lines[j]):
            j += 1
        body = [ln[indent:] if ln[:indent].strip() == "" else ln for ln in lines[i + 1 : j]]
        marker = _marker_before(lines, i)
        block = Block(doc, i + 1, lang, body, marker)
        if marker is not None and marker.startswith("doc-test"):
            for ln in marker.split("\n")[1:]:
                key, _, value = ln.partition(":")
                block.directives.setdefault(key.strip(), []).append(value.strip())
        blocks.append(block)
        i = j + 1
    return blocks


ALL_BLOCKS = [b for p in DOCS for b in read_blocks(p)]
RUNNABLE = [b for b in ALL_BLOCKS if b.kind not in (None, "not run")]
MARKED = [b for b in ALL_BLOCKS if b.kind == "not run"]


# --------------------------------------------------------------------------------------------- comparing output
NUMBER = r"[-+]?(?:\d+\.\d*|\.\d+|\d+)(?:[eE][-+]?\d+)?"
_TOKEN = re.compile(rf"(?P<wall>in {NUMBER} s wall)|(?P<num>(?<![\w.]){NUMBER}(?P<trunc>\.\.\.)?)|(?P<any>\.\.\.)")


def _normal(line: str) -> str:
    line = " ".join(line.split())
    return re.sub(r"([\[(]) | ([\])])", lambda m: m.group(1) or m.group(2), line)


def _number_ok(shown: str, actual: str, truncated: bool) -> bool:
    x, y = float(shown), float(actual)
    mant = shown.lower().split("e")[0]
    exp = int(shown.lower().split("e")[1]) if "e" in shown.lower() else 0
    decimals = len(mant.split(".")[1]) if "." in mant else 0
    unit = 10.0 ** (exp - decimals)
    rtol = RTOL if re.search(r"[.eE]", shown) and not truncated else 0.0  # an integer is a count: exact
    return abs(y - x) <= max((1.0 if truncated else 0.5) * unit * (1 + 1e-9), rtol * abs(x))


def match_line(shown: str, actual: str) -> bool:
    """Whether one output line matches its shown line (numbers within their digits, ``...`` any text)."""
    shown, actual = _normal(shown), _normal(actual)
    pattern, numbers, pos = [], [], 0
    for m in _TOKEN.finditer(shown):
        pattern.append(re.escape(shown[pos : m.start()]))
        if m.group("wall"):
            pattern.append(rf"in {NUMBER} s wall")
        elif m.group("num"):
            pattern.append(f"({NUMBER})")
            numbers.append((m.group("num").removesuffix("..."), bool(m.group("trunc"))))
        else:
            pattern.append(".*?")
        pos = m.end()
    pattern.append(re.escape(shown[pos:]))
    found = re.fullmatch("".join(pattern), actual)
    return found is not None and all(_number_ok(s, a, t) for (s, t), a in zip(numbers, found.groups(), strict=True))


def match_lines(shown: list[str], actual: list[str]) -> bool:
    """Whether output lines match the shown lines; a shown line ``...`` stands for any number of lines."""
    shown = [s for s in shown if s.strip()]
    actual = [a for a in actual if a.strip()]

    def rec(i: int, j: int) -> bool:
        if i == len(shown):
            return j == len(actual)
        if shown[i].strip() == "...":
            return any(rec(i + 1, k) for k in range(j, len(actual) + 1))
        return j < len(actual) and match_line(shown[i], actual[j]) and rec(i + 1, j + 1)

    return rec(0, 0)


def paraphrase_ok(said: str, printed: str) -> bool:
    """Whether every number and name of a comment that paraphrases an output appears, in order, in the output."""
    token = re.compile(rf"(?<![\w.]){NUMBER}|[A-Za-z_]\w*")
    out = token.findall(printed)
    k = 0
    for want in token.findall(said):
        is_number = re.fullmatch(NUMBER, want) is not None
        while k < len(out) and not (
            (out[k] == want) if not is_number else (re.fullmatch(NUMBER, out[k]) and _number_ok(want, out[k], False))
        ):
            k += 1
        if k == len(out):
            return False
        k += 1
    return True


def assert_output(where: str, what: str, shown: list[str], actual: list[str]) -> None:
    if not match_lines(shown, actual):
        raise AssertionError(
            f"{where}: the output of {what} differs from the shown output\n--- shown\n"
            + "\n".join(shown) + "\n--- printed today\n" + "\n".join(actual))  # fmt: skip


# --------------------------------------------------------------------------------------------- running
class Workspace:
    """One Markdown file's working folder (per test process): its file blocks written, its blocks run once each."""

    def __init__(self, doc: str, root: Path):
        self.doc, self.root = doc, root
        (root / "tmp").mkdir()
        (root / "examples").symlink_to(ROOT / "examples")
        self.blocks = [b for b in ALL_BLOCKS if b.doc == doc]
        self.done: dict[str, BaseException | None] = {}
        for b in self.blocks:  # the files the examples read, in the order of the text (a continued file appends)
            if b.kind == "file" and not self.committed(b):
                self.write_file_block(b)

    # paths: /tmp/ of the docs is the workspace's tmp/
    def local(self, text: str) -> str:
        return text.replace("/tmp/", f"{self.root}/tmp/")

    @staticmethod
    def committed(b: Block) -> bool:
        """Whether a file block shows a file of the repository."""
        name = b.file_path[0]  # type: ignore[index]
        return not name.startswith("/") and (ROOT / name).is_file()

    def write_file_block(self, b: Block) -> None:
        name, appended = b.file_path  # type: ignore[misc]
        target = Path(self.local(name))
        target = target if target.is_absolute() else self.root / target
        target.parent.mkdir(parents=True, exist_ok=True)
        with open(target, "a" if appended else "w") as f:
            f.write("\n".join(self.local(ln) for ln in b.body) + "\n")

    def run(self, b: Block) -> None:
        """Run one block (its ``after`` blocks first), once per process; a failure is raised again when asked."""
        if b.id not in self.done:
            self.done[b.id] = None
            try:
                for prefix in b.directives.get("after", []):
                    found = [o for o in self.blocks if any(c.startswith(prefix) for c in o.commands)]
                    assert found, f"{b.id}: no block of {self.doc} runs '$ {prefix}...'"
                    self.run(found[0])
                with self.inside():
                    RUNNERS[b.kind](self, b)  # type: ignore[index]
            except BaseException as exc:  # noqa: BLE001 - kept, and raised for each block that needs this one
                self.done[b.id] = exc
        if self.done[b.id] is not None:
            raise self.done[b.id]  # type: ignore[misc]

    @contextlib.contextmanager
    def inside(self):
        """The workspace as working folder, and not on ``sys.path`` (as for the ``hfvlab`` command)."""
        old_cwd, old_path, old_modules = os.getcwd(), list(sys.path), set(sys.modules)
        os.chdir(self.root)
        sys.path[:] = [p for p in sys.path if p not in ("", ".", str(self.root), old_cwd)]
        try:
            yield
        finally:
            os.chdir(old_cwd)
            sys.path[:] = old_path
            for name in set(sys.modules) - old_modules:  # modules imported from the workspace are forgotten
                f = getattr(sys.modules[name], "__file__", None) or ""
                if f.startswith(str(self.root)):
                    del sys.modules[name]

    # --- one command line
    def command(self, where: str, line: str) -> tuple[int, list[str]]:
        """Run a shell line; returns (exit status, compared output lines)."""
        m = re.search(r"\s#\s", line + " ")
        line, comment = (line[: m.start()], line[m.end() :]) if m else (line, "")
        line, comment = line.strip(), comment.strip()
        status, lines = 0, []
        for part in line.split(" && "):
            status, out = self._one(where, self.local(part), comment)
            lines += out
            if status != 0:
                break
        return status, lines

    def _one(self, where: str, line: str, comment: str) -> tuple[int, list[str]]:
        words = shlex.split(line)
        env = {}
        while words and re.fullmatch(r"[A-Z_][A-Z0-9_]*=.*", words[0]):
            k, _, v = words.pop(0).partition("=")
            env[k] = v
        redirect = None
        if ">" in words:
            k = words.index(">")
            redirect, words = words[k + 1], words[:k]
        for w in words:  # a .toml file no example wrote: the comment is its contents
            if w.endswith(".toml") and not (self.root / w).exists() and not Path(w).is_absolute() and comment:
                (self.root / w).write_text(_comment_toml(comment))
        out, err = io.StringIO(), io.StringIO()
        extra = [str(self.root / p) for p in env.get("PYTHONPATH", "").split(":") if p]
        sys.path[:0] = extra
        try:
            with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
                status = self._program(where, words)
        finally:
            del sys.path[: len(extra)]
        text = out.getvalue()
        if redirect is not None:
            (self.root / redirect).write_text(text)
            text = ""
        errors = [ln for ln in err.getvalue().splitlines() if ln.startswith("hfvlab: error:")]
        return status, text.splitlines() + errors

    def _program(self, where: str, words: list[str]) -> int:
        from hfvlab.cli import main

        prog, args = words[0], words[1:]
        if prog == "hfvlab":
            return main(args)
        if prog == "cat":
            for a in args:
                sys.stdout.write(Path(a).read_text())
            return 0
        if prog == "python" and args[:1] == ["-c"]:
            exec(compile(args[1], where, "exec"), {"__name__": "__main__"})
            return 0
        if prog == "python":
            old_argv = sys.argv
            sys.argv = list(args)
            try:
                runpy.run_path(args[0], run_name="__main__")
            except SystemExit as exc:
                return int(exc.code or 0)
            finally:
                sys.argv = old_argv
            return 0
        raise AssertionError(f"{where}: the tests cannot run '{prog}'; mark the block (<!-- {NOT_RUN} ... -->)")


def _comment_toml(comment: str) -> str:
    """``[gains.Q] kapa = 10`` -> a TOML file of that table and key."""
    m = re.fullmatch(r"(\[[^\]]+\])?\s*(.*)", comment)
    head, rest = m.group(1), m.group(2)
    return (f"{head}\n" if head else "") + rest + "\n"


def run_shell(ws: Workspace, b: Block) -> None:
    cmd, shown = None, []
    pending = []
    for ln in b.body:
        if ln.startswith("$ "):
            if cmd is not None:
                pending.append((cmd, shown))
            cmd, shown = ln[2:], []
        elif cmd is not None:
            shown.append(ln)
    pending.append((cmd, shown))
    for cmd, shown in pending:
        status, actual = ws.command(b.id, cmd)
        error = any(s.startswith("hfvlab: error:") for s in shown)
        assert status == (2 if error else 0), f"{b.id}: '$ {cmd}' exited with {status}\n" + "\n".join(actual)
        if "excerpt" in b.directives:  # the shown lines are some of the printed ones, in order
            shown = ["..."] + [x for s in shown for x in (s, "...")]
        assert_output(b.id, f"'$ {cmd}'", [ws.local(s) for s in shown], actual)


def run_commands(ws: Workspace, b: Block) -> None:
    for ln in b.body:
        cmd = ln.split(" #")[0].strip()
        if cmd:
            status, actual = ws.command(b.id, cmd)
            assert status == 0, f"{b.id}: '{cmd}' exited with {status}\n" + "\n".join(actual)


def _expected_comments(source: str) -> dict[int, list[str]]:
    """``# -> TEXT`` comments by line."""
    found: dict[int, list[str]] = {}
    for tok in tokenize.generate_tokens(io.StringIO(source).readline):
        if tok.type == tokenize.COMMENT and tok.string.startswith("# ->"):
            found.setdefault(tok.start[0], []).append(tok.string[4:].strip())
    return found


def run_python(ws: Workspace, b: Block) -> None:
    source = ws.local("\n".join(b.body)) + "\n"
    tree = ast.parse(source)
    comments = _expected_comments(source)
    starts = [s.lineno for s in tree.body]
    ns: dict = {"__name__": "__main__"}
    sys.path.insert(0, str(ws.root))  # as for a script in the working folder
    for k, stmt in enumerate(tree.body):
        last = starts[k + 1] - 1 if k + 1 < len(starts) else len(b.body)
        shown = [t for ln in sorted(comments) if stmt.lineno <= ln <= last for t in comments[ln]]
        out = io.StringIO()
        with contextlib.redirect_stdout(out):
            exec(compile(ast.Module([stmt], []), f"{b.id}", "exec"), ns)
        text = ast.get_source_segment(source, stmt)
        where = f"{b.id} (line {b.line + stmt.lineno})"
        if shown:
            assert_output(where, text.split("\n")[0], shown, out.getvalue().splitlines())
        if any(text.startswith(d) for d in b.directives.get("paraphrased output", [])):
            said = source.split("\n")[stmt.end_lineno - 1].split("#", 1)[1]
            assert paraphrase_ok(said, out.getvalue()), (
                f"{where}: '{said.strip()}' does not say what it printed:\n{out.getvalue()}"
            )


def run_doctest(ws: Workspace, b: Block) -> None:
    examples, cur = [], None
    for ln in b.body:
        if ln.startswith(">>> "):
            cur = [[ln[4:]], []]
            examples.append(cur)
        elif ln.startswith("... ") and cur is not None and not cur[1]:
            cur[0].append(ln[4:])
        elif cur is not None:
            cur[1].append(ln)
    ns: dict = {"__name__": "__main__"}
    sys.path.insert(0, str(ws.root))
    for src, shown in examples:
        out = io.StringIO()
        code = ws.local("\n".join(src)) + "\n"
        with contextlib.redirect_stdout(out):
            exec(compile(code, b.id, "single"), ns)
        assert_output(b.id, f"'>>> {src[0]}'", [ws.local(s) for s in shown], out.getvalue().splitlines())


def run_output(ws: Workspace, b: Block) -> None:
    for cmd in b.directives["output of"]:
        status, actual = ws.command(b.id, cmd)
        assert status == 0, f"{b.id}: '{cmd}' exited with {status}"
        assert_output(b.id, f"'{cmd}'", [ws.local(s) for s in b.body], actual)


def run_plan_fragment(ws: Workspace, b: Block) -> None:
    from hfvlab.campaigns.plan import CampaignPlan

    (base,) = b.directives["plan fragment"]
    plan = json.loads(base) | tomllib.loads("\n".join(b.body))
    CampaignPlan.from_mapping(plan)


def run_file(ws: Workspace, b: Block) -> None:
    # the workspace holds the file already: here a repository file is compared, a written one parsed
    name = b.file_path[0]  # type: ignore[index]
    text = "\n".join(b.body) + "\n"
    if ws.committed(b):
        assert tomllib.loads(text) == tomllib.loads((ROOT / name).read_text()), f"{b.id}: differs from {name}"
    elif name.endswith(".toml"):
        tomllib.loads(text)
    else:
        compile(text, b.id, "exec")
    for cmd in b.directives.get("run", []):
        status, actual = ws.command(b.id, cmd)
        assert status == 0, f"{b.id}: '{cmd}' exited with {status}\n" + "\n".join(actual)


RUNNERS = {"shell": run_shell, "commands": run_commands, "python": run_python, "doctest": run_doctest,
           "output": run_output, "plan fragment": run_plan_fragment, "file": run_file}  # fmt: skip


@pytest.fixture(scope="session")
def workspaces(tmp_path_factory):
    made: dict[str, Workspace] = {}

    def get(doc: str) -> Workspace:
        if doc not in made:
            made[doc] = Workspace(doc, tmp_path_factory.mktemp(Path(doc).stem))
        return made[doc]

    return get


# --------------------------------------------------------------------------------------------- the tests
def test_every_block_is_run_or_marked():
    unknown = [b.id for b in ALL_BLOCKS if b.kind is None]
    assert not unknown, f"fenced blocks neither run by a rule nor marked '<!-- {NOT_RUN} REASON -->': {unknown}"
    bad = [b.id for b in ALL_BLOCKS if b.marker and b.marker.startswith("doc-test") and set(b.directives) - DIRECTIVES]
    assert not bad, f"unknown doc-test directives: {bad}"
    for path in DOCS:  # no fence escaped the reader: each block is an opening and a closing fence
        fences = sum(1 for ln in path.read_text().split("\n") if ln.strip().startswith("```"))
        assert fences == 2 * sum(1 for b in ALL_BLOCKS if b.doc == str(path.relative_to(ROOT))), path.name


def test_markers_stand_right_before_a_block():
    # a marker separated from its block by a blank line or text would leave the block unmarked, silently
    for path in DOCS:
        lines = path.read_text().split("\n")
        for i, ln in enumerate(lines):
            if NOT_RUN in ln or "<!-- doc-test" in ln:
                j = i
                while "-->" not in lines[j]:
                    j += 1
                assert re.match(r"^\s*```", lines[j + 1]), f"{path.name}:{i + 1}: a marker not right before a fence"


@pytest.mark.parametrize("block", MARKED, ids=lambda b: b.id)
def test_a_block_not_run_says_why(block):
    # the reason names why the block is not run and what checks it instead
    assert len(block.not_run_reason.split()) >= 6, f"{block.id}: say why it is not run, and what checks it instead"


@pytest.mark.parametrize("block", RUNNABLE, ids=lambda b: b.id)
def test_example(block, workspaces):
    workspaces(block.doc).run(block)


def test_the_output_comparison():
    assert match_line("IAE_h 1533.58... x", "IAE_h 1533.5861 x")
    assert not match_line("IAE_h 1533.58... x", "IAE_h 1533.60 x")
    assert match_line("t = 0.177 s", "t =  0.17700000000000013 s")
    assert not match_line("t = 0.177 s", "t = 0.1776 s")
    assert match_line("flown in 0.18 s wall (433 steps)", "flown in 12.3 s wall (433 steps)")
    assert not match_line("(433 steps)", "(438 steps)")
    assert match_line("[ 0.     0.5 ]", "[0. 0.5]") and match_line("paper-v1 / pca ...", "paper-v1 / pca (x)")
    assert not match_line("paper-v1", "paper-v2")
    assert match_lines(["a", "...", "d"], ["a", "b", "c", "d"]) and match_lines(["a", "...", "d"], ["a", "d"])
    assert not match_lines(["a", "d"], ["a", "b", "d"])
    assert match_line("J = -0.0808 x 1e-09", "J = -0.080815 x 1e-09") and not match_line("12 runs", "13 runs")
    said = "-0.1409 ± 0.789j 1/s, zeta 0.176: h_hat, h"
    assert paraphrase_ok(said, "-0.1409 ± 0.789j 1/s  omega_n = 0.8015 rad/s, zeta = 0.176   h_hat 25%, h 24%")
    assert not paraphrase_ok(said, "-0.1409 ± 0.789j 1/s  omega_n = 0.8015 rad/s, zeta = 0.18   h_hat 25%, h 24%")
    assert not paraphrase_ok(said, "-0.1409 ± 0.789j 1/s  omega_n = 0.8015 rad/s, zeta = 0.176   h 24%, h_hat 25%")
