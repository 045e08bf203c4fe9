"""Structure rules that keep the packages readable: motionkit never imports gad, no import cycle (function-level
imports included), no function longer than 60 lines, no module longer than 400."""

from __future__ import annotations

import ast
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("motionkit", "gad")


def _modules() -> dict[str, Path]:
    out = {}
    for pkg in PACKAGES:
        for f in (ROOT / pkg).rglob("*.py"):
            rel = f.relative_to(ROOT).with_suffix("")
            parts = list(rel.parts)
            if parts[-1] == "__init__":
                parts = parts[:-1]
            out[".".join(parts)] = f
    return out


def _type_checking_only(tree: ast.AST) -> set[int]:
    """ids of the import nodes under ``if TYPE_CHECKING:`` (never run)."""
    out: set[int] = set()
    for n in ast.walk(tree):
        if isinstance(n, ast.If) and isinstance(n.test, ast.Name) and n.test.id == "TYPE_CHECKING":
            out |= {id(m) for b in n.body for m in ast.walk(b)}
    return out


def _imports(tree: ast.AST, top_level_only: bool) -> set[str]:
    """Modules a file imports when run, each with its parent packages (importing a.b.c runs a and a.b)."""
    nodes = tree.body if top_level_only else list(ast.walk(tree))  # type: ignore[attr-defined]
    skip = _type_checking_only(tree)
    out: set[str] = set()
    for n in nodes:
        if id(n) in skip:
            continue
        if isinstance(n, ast.Import):
            out |= {a.name for a in n.names}
        elif isinstance(n, ast.ImportFrom) and n.module and n.level == 0:
            out.add(n.module)
            out |= {f"{n.module}.{a.name}" for a in n.names}
    return out | {".".join(m.split(".")[:k]) for m in out for k in range(1, m.count(".") + 1)}


def test_motionkit_never_imports_gad():
    bad = []
    for name, f in _modules().items():
        if name.startswith("motionkit"):
            bad += [
                f"{name} -> {m}" for m in _imports(ast.parse(f.read_text()), top_level_only=False) if m.split(".")[0] == "gad"
            ]
    assert not bad, bad


def test_no_import_cycle():
    """Over every import, function-level ones too (a cycle hidden inside a function is still a cycle)."""
    mods = _modules()
    graph = {}
    for name, f in mods.items():
        imports = _imports(ast.parse(f.read_text()), top_level_only=False)
        deps = {m for m in imports if m in mods and m != name and not name.startswith(m + ".")}  # own packages: already running
        graph[name] = deps
    state: dict[str, int] = {}
    stack: list[str] = []

    def visit(n: str) -> list[str] | None:
        state[n] = 1
        stack.append(n)
        for d in graph[n]:
            if state.get(d) == 1:
                return stack[stack.index(d) :] + [d]
            if d not in state and (c := visit(d)):
                return c
        stack.pop()
        state[n] = 2
        return None

    for n in graph:
        if n not in state:
            cycle = visit(n)
            assert cycle is None, " -> ".join(cycle)


def test_no_function_over_60_lines():
    long = []
    for name, f in _modules().items():
        for n in ast.walk(ast.parse(f.read_text())):
            if isinstance(n, ast.FunctionDef | ast.AsyncFunctionDef) and n.end_lineno - n.lineno + 1 > 60:
                long.append(f"{name}.{n.name}: {n.end_lineno - n.lineno + 1} lines")
    assert not long, long


def test_no_module_over_400_lines():
    long = {name: n for name, f in _modules().items() if (n := len(f.read_text().splitlines())) > 400}
    assert not long, long


GAD_COMMANDS = (
    "gad.train",
    "gad.evaluate",
    "gad.compare",
    "gad.play",
    "gad.export",
    "gad.showcase",
    "gad.style_gap",
    "gad.plots",
    "gad.limp",
)
"""The ``python -m`` commands of gad: thin command lines over the library modules."""
CLI_ENTRY_POINTS = ("motionkit.cli", *GAD_COMMANDS)
"""Modules whose function-level imports keep ``--help`` fast (they import a stage only when it runs)."""


def _is_entry_point(name: str) -> bool:
    return any(name == p or name.startswith(p + ".") for p in CLI_ENTRY_POINTS)


def test_command_lines_import_no_heavy_library_before_they_run():
    """``--help`` of every command answers without torch, mujoco or rerun: importing a command module and
    running it with ``--help`` loads none of them."""
    code = (
        "import contextlib, importlib, io, sys\n"
        f"for name in {CLI_ENTRY_POINTS!r}:\n"
        "    with contextlib.redirect_stdout(io.StringIO()), contextlib.suppress(SystemExit):\n"
        "        importlib.import_module(name).main(['--help'])\n"
        "print(sorted(h for h in ('torch', 'mujoco', 'rerun', 'matplotlib') if h in sys.modules))"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True, cwd=ROOT)
    assert out.stdout.strip() == "[]", out.stdout + out.stderr


def test_own_modules_are_imported_at_the_top_outside_the_cli_entry_points():
    """Function-level imports are for heavy third-party libraries (mujoco, torch, rerun, ...); one of the
    project's own modules inside a function hides a dependency (at most 10 allowed)."""
    inside = []
    for name, f in _modules().items():
        if _is_entry_point(name):
            continue
        tree = ast.parse(f.read_text())
        skip = _type_checking_only(tree)
        for fn in ast.walk(tree):
            if isinstance(fn, ast.FunctionDef | ast.AsyncFunctionDef):
                for n in ast.walk(fn):
                    if id(n) in skip or not isinstance(n, ast.Import | ast.ImportFrom):
                        continue
                    mods = [a.name for a in n.names] if isinstance(n, ast.Import) else [n.module or ""]
                    inside += [f"{name}.{fn.name}: {m}" for m in mods if m.split(".")[0] in PACKAGES]
    assert len(inside) <= 10, inside
