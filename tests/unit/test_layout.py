"""Architecture rules of STYLE.md that a grep can check."""

import re

from tests.conftest import ROOT

FEDEM = ROOT / "fedem"


def sources(sub=""):
    return [p for p in (FEDEM / sub).rglob("*.py")]


def test_only_dolfinx_shim_branches_on_version():
    pat = re.compile(r"NEW_API|__version__|hasattr\((fem|geometry|plot|dio|la|dmesh)\b")
    offenders = [p.relative_to(ROOT) for p in sources()
                 if p.name != "_dolfinx.py" and p.name != "cli.py"
                 and p.name != "__init__.py" and pat.search(p.read_text())]
    assert not offenders, f"version branches outside fedem/_dolfinx.py: {offenders}"


def test_physics_modules_keep_their_boundaries():
    imp = re.compile(r"^\s*(from|import)\s+([\w.]+)", re.M)
    for p in sources("fluid") + sources("mesh") + sources("vof"):
        mods = [m.group(2) for m in imp.finditer(p.read_text())]
        assert not any(m.startswith(("numba", "fedem.dem")) or m in (".dem", "..dem")
                       for m in mods), p
    # compiled loops take their flags from fedem._jit: in vof/, the one kernel file
    uses = [p.name for p in sources("fluid") + sources("mesh") + sources("vof")
            if re.search(r"^from \.\.(_jit| import _jit)", p.read_text(), re.M)]
    assert sorted(uses) == ["advection.py", "stage.py"], uses
    for p in sources("dem") if (FEDEM / "dem").exists() else []:
        mods = [m.group(2) for m in imp.finditer(p.read_text())]
        assert not any(m.startswith(("dolfinx", "ufl")) for m in mods), p


def test_reference_data_come_from_the_repository():
    """Tests, demos and benchmarks read demos/reference, never ../shared (absent in
    containers and fresh clones elsewhere)."""
    offenders = [p.relative_to(ROOT) for d in ("tests", "demos", "benchmarks", "fedem")
                 for p in (ROOT / d).rglob("*.py")
                 if re.search(r"[\"']shared[\"']|[\"']\.\./shared/", p.read_text())
                 and p.name != "test_layout.py"]
    assert not offenders, offenders
