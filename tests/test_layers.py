"""The layers as declared: pure model modules below the study, the study below the pipeline and the CLI;
the report formats what the runner loads (it never reads or writes a run folder), and no two modules import
each other (issue 22: study <-> breakaway, pipeline <-> report).

Every import is counted, those inside functions too: a deferred import is still a dependency.
"""

import ast
from pathlib import Path

import pytest

SRC = Path(__file__).resolve().parents[1] / "src"

#: Pure model code: no I/O layers, no orchestrator above it.
PURE = ("feedmix.params", "feedmix.designs", "feedmix.dynamics", "feedmix.simulate", "feedmix.dutycycle",
        "feedmix.wear", "feedmix.breakaway", "feedmix.laws", "feedmix.settings", "feedmix.bands")
ABOVE = ("feedmix.study", "feedmix.pipeline", "feedmix.cli", "feedmix.report", "feedmix.config")


def _modules() -> dict:
    out = {}
    for p in (SRC / "feedmix").rglob("*.py"):
        if "_bundled" in p.parts:
            continue
        parts = p.relative_to(SRC).with_suffix("").parts
        out[".".join(parts[:-1] if parts[-1] == "__init__" else parts)] = p
    return out


def _imports(name: str, path: Path, modules: dict) -> set:
    package = name if path.name == "__init__.py" else name.rsplit(".", 1)[0]
    found = set()
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")[:len(package.split(".")) - (node.level - 1)]
                target = ".".join(base + ([node.module] if node.module else []))
            else:
                target = node.module or ""
            for cand in [target, *(f"{target}.{a.name}" for a in node.names)]:
                if cand in modules and cand != name:
                    found.add(cand)
        elif isinstance(node, ast.Import):
            found |= {a.name for a in node.names if a.name in modules and a.name != name}
    return found


MODULES = _modules()
GRAPH = {name: _imports(name, path, MODULES) for name, path in MODULES.items()}


def _unit(name: str) -> str:
    """A top-level module or sub-package (feedmix.fusion.kalman -> feedmix.fusion)."""
    return ".".join(name.split(".")[:2])


def test_no_two_units_import_each_other():
    units = {}
    for a, targets in GRAPH.items():
        for b in targets:
            if _unit(a) != _unit(b):
                units.setdefault(_unit(a), set()).add(_unit(b))
    cycles = sorted({tuple(sorted((a, b))) for a, bs in units.items() for b in bs if a in units.get(b, ())})
    assert cycles == []


@pytest.mark.parametrize("name", PURE)
def test_pure_model_code_imports_nothing_above_it(name):
    above = {t for t in GRAPH[name] if t.startswith(ABOVE)}
    assert above == set(), f"{name} imports {sorted(above)}"


def test_the_report_neither_reads_nor_writes_a_run_folder():
    report = {t for n, ts in GRAPH.items() if n.startswith("feedmix.report") for t in ts}
    assert not {t for t in report if t.startswith(("feedmix.pipeline", "feedmix.cli"))}


def test_no_private_name_is_imported_across_modules():
    bad = []
    for name, path in MODULES.items():
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            if isinstance(node, ast.ImportFrom) and (node.level or (node.module or "").startswith("feedmix")):
                bad += [f"{name}: {a.name}" for a in node.names
                        if a.name.startswith("_") and not a.name.startswith("__")]
    assert bad == []
