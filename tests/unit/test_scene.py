"""Scenes: TOML round trip, good scenes, and a table of bad scenes that each end
in one line naming the offending key (Python API and `fedem check`, exit 2)."""

from __future__ import annotations

import copy
import inspect
import os
import subprocess
import sys

import numpy as np
import pytest

from fedem import scene as sc
from fedem.scene import Scene, SceneError
from tests.conftest import ROOT

SITE = str(ROOT / "meshes" / "site_reservoir.geo")


def dam_break() -> dict:
    """A 2-D planar tank with a water column and one sphere on the floor side."""
    return {
        "name": "dam break with a sphere",
        "domain": {"builder": "tank", "mode": "planar",
                   "params": {"size": [0.584, 0.35], "h": 0.01}},
        "phases": {"initial": {"kind": "box", "lo": [0.0, 0.0], "hi": [0.146, 0.292]}},
        "boundary": {"top": {"kind": "open_top"}, "left": {"kind": "free_slip"}},
        "bodies": [{"template": "sphere", "params": {"R": 0.02}, "density": 2650.0,
                    "placement": {"kind": "one", "position": [0.4, 0.1]}}],
        "time": {"end": 0.5, "dt_max": 1e-3},
        "numerics": {"dem_substeps": 50},
        "output": {"fields": ["u", "p", "alpha", "beta"], "tracks": [0],
                   "gauges": [{"name": "G1", "points": [[0.3], [0.5]]}]},
    }


def dry_grains() -> dict:
    """dam_break's sphere without any fluid: the DEM alone, whose sub-step
    dt_max / dem_substeps the scene checks (with a fluid the coupling picks it)."""
    d = dam_break()
    d["phases"] = {"fluid": False}
    del d["boundary"]
    d["output"] = {"fields": [], "tracks": [0]}
    return d


def planar_water() -> dict:
    """dam_break's tank full of water: one phase (velocity inlets are one-phase)."""
    return edit(dam_break(), "phases.initial", delete=True)


def falling_sphere_3d() -> dict:
    """A sphere on the vertical centre line of a 3-D tank full of water."""
    return {
        "domain": {"builder": "tank", "mode": "3d",
                   "params": {"size": [0.1, 0.1, 0.3], "h": 0.002}},
        "bodies": [{"template": "sphere", "params": {"R": 0.005}, "density": 2500.0,
                    "placement": {"kind": "one", "position": [0.05, 0.05, 0.25]}}],
        "time": {"end": 1.0, "dt_max": 1e-3},
        "numerics": {"dem_substeps": 50},
        "output": {"fields": ["u", "p", "beta"]},
    }


def reservoir() -> dict:
    """The gmsh site: water at 0.8 m, two rocks on the bank, gauges along it."""
    return {
        "domain": {"file": SITE, "mode": "3d"},
        "phases": {"initial": {"kind": "level", "level": 0.8}},
        "boundary": {"top": {"kind": "open_top"}, "far_end": {"kind": "free_slip"}},
        "bodies": [{"template": "rock", "density": 2650.0,
                    "params": {"R": 0.2, "elongation": 1.3, "n_spheres": 6, "seed": 3},
                    "placement": {"kind": "list",
                                  "positions": [[1.0, 1.0, 0.95], [1.0, 2.0, 0.95]]}}],
        "time": {"end": 2.0, "dt_max": 2e-3},
        "numerics": {"dem_substeps": 100, "min_cells_per_diameter": 2},
        "output": {"gauges": [{"name": "along", "start": [2.0, 1.5], "end": [5.5, 1.5],
                               "n": 8}]},
    }


def edit(base: dict, path: str, value=None, delete: bool = False) -> dict:
    """A copy of `base` with the dotted path (a.b[2].c) set to value or deleted."""
    d = copy.deepcopy(base)
    parts = [int(p) if p.isdigit() else p
             for p in path.replace("[", ".").replace("]", "").split(".")]
    node = d
    for p in parts[:-1]:
        node = node.setdefault(p, {}) if isinstance(p, str) else node[p]
    if delete:
        del node[parts[-1]]
    else:
        node[parts[-1]] = value
    return d


def axisym(**body) -> dict:
    d = edit(dam_break(), "domain.mode", "axisymmetric")
    d = edit(d, "boundary.left", {"kind": "free_slip"})
    return edit(d, "bodies[0].placement.position", body.get("position", [0.0, 0.1]))


def two_bodies() -> dict:
    d = dam_break()
    d["bodies"].append({"template": "two_sphere", "params": {"R": 0.02, "separation": 0.02},
                        "density": 2650.0,
                        "placement": {"kind": "random", "count": 500, "seed": 1,
                                      "region": {"lo": [0.2, 0.005], "hi": [0.58, 0.3]}}})
    return d


# (case id, scene dict, expected key, words the message must contain)
BAD = [
    ("unknown top-level key", edit(dam_break(), "bodys", []), "bodys", "did you mean 'bodies'"),
    ("unknown nested key", edit(edit(dam_break(), "time.ed", 1.0), "time.end", delete=True),
     "time.ed", "did you mean 'end'"),
    ("missing required", edit(dam_break(), "time", delete=True), "time", "missing"),
    ("string for a number", edit(dam_break(), "time.end", "1"), "time.end", "expected a number"),
    ("negative end time", edit(dam_break(), "time.end", -1.0), "time.end", "> 0"),
    ("dt bounds swapped", edit(dam_break(), "time.dt_min", 1.0), "time.dt_min", "exceeds"),
    ("unknown mode", edit(dam_break(), "domain.mode", "2d"), "domain.mode", "planar"),
    ("unknown builder", edit(dam_break(), "domain.builder", "tanks"), "domain.builder",
     "did you mean 'tank'"),
    ("builder and file", edit(dam_break(), "domain.file", SITE), "domain", "exactly one"),
    ("ramp longer than the flume", {"domain": {"builder": "flume", "mode": "planar", "params": {
        "length": 2.0, "height": 0.4, "ramp_angle": 30.0, "ramp_length": 0.9, "h": 0.1}},
        "time": {"end": 1.0}}, "domain.params.ramp_length", "must fit inside"),
    ("unknown builder parameter", edit(dam_break(), "domain.params.hh", 0.01),
     "domain.params.hh", "did you mean 'h'"),
    ("negative mesh size", edit(dam_break(), "domain.params.h", -0.01), "domain.params.h", "> 0"),
    ("3 lengths in 2-D", edit(dam_break(), "domain.params.size", [1.0, 1.0, 1.0]),
     "domain.params.size", "2 lengths"),
    ("missing mesh file", edit(edit(dam_break(), "domain.builder", ""), "domain.file",
                               "no/such.geo"), "domain.file", "does not exist"),
    ("boundary tag not in tank", edit(dam_break(), "boundary.inlet", {"kind": "outlet"}),
     "boundary.inlet", "valid: bottom, left, right, top"),
    ("boundary tag not in the .geo", edit(reservoir(), "boundary.walls", {"kind": "no_slip"}),
     "boundary.walls", "bank, bed, far_end"),
    ("unknown boundary kind", edit(dam_break(), "boundary.top.kind", "opentop"),
     "boundary.top.kind", "did you mean 'open_top'"),
    ("key of another kind", edit(dam_break(), "boundary.left", {"kind": "no_slip", "p": 0.0}),
     "boundary.left.p", "unknown key for kind 'no_slip'"),
    ("inlet value of 3 components",
     edit(planar_water(), "boundary.left", {"kind": "velocity_inlet", "value": [1.0, 0.0, 0.0]}),
     "boundary.left.value", "2 components"),
    ("inlet expression with an unknown name",
     edit(planar_water(), "boundary.left",
          {"kind": "velocity_inlet", "value": ["sin(w*t)", 0.0]}),
     "boundary.left.value[0]", "unknown name 'w'"),
    ("unknown template", edit(dam_break(), "bodies[0].template", "sphre"), "bodies[0].template",
     "did you mean 'sphere'"),
    ("negative radius", edit(dam_break(), "bodies[0].params.R", -0.01), "bodies[0].params.R",
     "> 0"),
    ("zero density", edit(dam_break(), "bodies[0].density", 0.0), "bodies[0].density", "> 0"),
    ("restitution above 1", edit(dam_break(), "bodies[0].material", {"e": 1.5}),
     "bodies[0].material.e", "(0, 1]"),
    ("position of 3 numbers in 2-D", edit(dam_break(), "bodies[0].placement.position",
                                          [0.4, 0.1, 0.0]),
     "bodies[0].placement.position", "needs 2 coordinates"),
    ("a string coordinate", edit(dam_break(), "bodies[0].placement.position", [0.4, "a"]),
     "bodies[0].placement.position[1]", "expected a number"),
    ("body outside the domain", edit(dam_break(), "bodies[0].placement.position", [0.7, 0.1]),
     "bodies[0].placement.position", "outside the domain"),
    ("body overlaps the floor", edit(dam_break(), "bodies[0].placement.position", [0.4, 0.01]),
     "bodies[0].placement.position", "overlaps the wall 'bottom'"),
    ("bodies overlap each other",
     edit(dam_break(), "bodies[0].placement", {"kind": "list",
                                              "positions": [[0.4, 0.1], [0.43, 0.1]]}),
     "bodies[0].placement.positions[1]", "overlaps clump 0"),
    ("random packing does not fit", two_bodies(), "bodies[1].placement.count",
     "only"),
    ("DEM sub-step above the critical step", edit(dry_grains(), "numerics.dem_substeps", 2),
     "time.dt_max", "critical step"),
    ("mesh too coarse for the body", edit(dam_break(), "domain.params.h", 0.03),
     "domain.params.h", "cells per diameter"),
    ("body off the axis", axisym(position=[0.1, 0.1]), "bodies[0].placement.position",
     "on the axis"),
    ("no-slip on the axis", edit(axisym(), "boundary.left", {"kind": "no_slip"}),
     "boundary.left.kind", "axis"),
    ("water heavier than... air", edit(dam_break(), "phases.air", {"rho": 2000.0, "mu": 1e-5}),
     "phases.air.rho", "not lighter"),
    ("unknown initial region", edit(dam_break(), "phases.initial", {"kind": "blob"}),
     "phases.initial.kind", "did you mean 'box'"),
    ("bad expression", edit(dam_break(), "phases.initial",
                            {"kind": "expression", "expression": "(x < 0.1) & (yy < 0.2)"}),
     "phases.initial.expression", "unknown name 'yy'"),
    ("expression outside [0, 1]", edit(dam_break(), "phases.initial",
                                       {"kind": "expression", "expression": "2 * x / 0.584"}),
     "phases.initial.expression", "[0, 1]"),
    ("unknown output field", edit(dam_break(), "output.fields", ["u", "alfa"]),
     "output.fields[1]", "did you mean 'alpha'"),
    ("alpha without a free surface", edit(dam_break(), "phases.initial", delete=True),
     "output.fields[2]", "free surface"),
    ("gauge off the domain", edit(dam_break(), "output.gauges[0].points", [[0.9]]),
     "output.gauges[0].points[0]", "misses the domain"),
    ("track of a clump that does not exist", edit(dam_break(), "output.tracks", [3]),
     "output.tracks[0]", "does not exist"),
    ("P1/P1 asked for", edit(dam_break(), "numerics.degree", 1), "numerics.degree", ">= 2"),
    ("unknown PETSc solver", edit(dam_break(), "numerics.petsc", {"momentm": {"ksp_type": "cg"}}),
     "numerics.petsc.momentm", "did you mean 'momentum'"),
    ("an air CFL below the water's", edit(dam_break(), "time.air_cfl", 0.1), "time.air_cfl",
     ">= time.cfl"),
    ("a kept LU without the water/air solver", edit(dry_grains(), "numerics.reuse_lu", 20),
     "numerics.reuse_lu", "water/air scenes only"),
    ("an unknown linear solver", edit(dam_break(), "numerics.linear_solver", "mumps"),
     "numerics.linear_solver", "must be one of"),
    ("a block solver with a kept LU",
     edit(edit(dam_break(), "numerics.reuse_lu", 10), "numerics.linear_solver", "block"),
     "numerics.linear_solver", "keeps no LU"),
    ("a water/air inlet that does not say what enters",
     edit(dam_break(), "boundary.left", {"kind": "velocity_inlet", "value": [0.1, 0.0]}),
     "boundary.left.alpha", "missing: a velocity inlet of a water/air scene"),
    ("an inlet water fraction above 1",
     edit(dam_break(), "boundary.left", {"kind": "velocity_inlet", "value": [0.1, 0.0],
                                          "alpha": "2 * (y < 0.1)"}),
     "boundary.left.alpha", "must lie in [0, 1]"),
    ("an inlet water fraction with one phase",
     edit(planar_water(), "boundary.left", {"kind": "velocity_inlet", "value": [0.1, 0.0],
                                             "alpha": 1.0}),
     "boundary.left.alpha", "water/air scenes only"),
    ("an unknown gravity form", edit(dam_break(), "numerics.gravity_form", "surface"),
     "numerics.gravity_form", "must be one of"),
    ("an inertia for one phase", edit(falling_sphere_3d(), "numerics.inertia", "energy"),
     "numerics.inertia", "water/air scenes only"),
    ("the consistent inertia on an axisymmetric domain",
     edit(axisym(), "numerics.inertia", "consistent"), "numerics.inertia",
     "planar and 3-D"),
    ("an unknown convection form", edit(falling_sphere_3d(), "numerics.convection", "upwind"),
     "numerics.convection", "must be one of"),
    ("a convection form for water/air", edit(dam_break(), "numerics.convection", "advective"),
     "numerics.convection", "one-phase scenes only"),
    ("a convection form without a fluid", edit(dry_grains(), "numerics.convection", "skew"),
     "numerics.convection", "a dry scene has no flow"),
]


@pytest.mark.parametrize("data, key, words", [c[1:] for c in BAD], ids=[c[0] for c in BAD])
def test_bad_scene_names_the_key(data, key, words):
    with pytest.raises(SceneError) as err:
        Scene.from_dict(data, base=ROOT).validate()
    e = err.value
    assert e.key == key, str(e)
    assert words in e.message, str(e)
    assert str(e).startswith(f"{key}: ") and "\n" not in str(e)


def test_the_table_is_long_enough_and_keys_are_distinct_problems():
    assert len(BAD) >= 20
    assert len({c[0] for c in BAD}) == len(BAD)


def fedem(*args, cwd=ROOT):
    return subprocess.run([sys.executable, "-m", "fedem.cli", *args], capture_output=True,
                          text=True, cwd=cwd, env=dict(os.environ), timeout=300)


@pytest.mark.parametrize("case", ["unknown nested key", "body overlaps the floor",
                                  "DEM sub-step above the critical step",
                                  "unknown boundary kind"])
def test_fedem_check_bad_scene_exit_2_one_line(tmp_path, case):
    data, key, words = next(c[1:] for c in BAD if c[0] == case)
    path = tmp_path / "scene.toml"
    path.write_text(sc.dumps_toml(data))
    r = fedem("check", str(path))
    assert r.returncode == 2, r.stdout + r.stderr
    assert "Traceback" not in r.stderr
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and f"{key}: " in lines[0] and words in lines[0], r.stderr


@pytest.mark.filterwarnings("ignore::DeprecationWarning")  # hidden outside pytest too
def test_every_bad_scene_through_fedem_check_is_one_line_exit_2(tmp_path, capsys):
    """The whole table through the command line's own entry (in this process, so
    that 48 scenes cost one import): exit code 2, one line on stderr naming the key,
    nothing on stdout; an exception escaping `fedem check` fails the test."""
    from fedem import cli

    for i, (case, data, key, words) in enumerate(BAD):
        path = tmp_path / f"bad{i}.toml"
        path.write_text(sc.dumps_toml(data))
        code = cli.main(["check", str(path)])
        out, err = capsys.readouterr()
        lines = err.strip().splitlines()
        assert code == 2 and not out, f"{case}: exit {code}, stdout {out!r}"
        assert len(lines) == 1 and f"{key}: " in lines[0] and words in lines[0], (case, err)


def test_fedem_check_bad_toml_exit_2(tmp_path):
    path = tmp_path / "broken.toml"
    path.write_text("[time]\nend = \n")
    r = fedem("check", str(path))
    assert r.returncode == 2 and "Traceback" not in r.stderr
    assert "not valid TOML" in r.stderr and len(r.stderr.strip().splitlines()) == 1


@pytest.mark.parametrize("name", ["dam_break.toml", "falling_sphere.toml", "landslide.toml",
                                  "landslide_3d.toml"])
def test_demo_scenes_check_ok(name):
    r = fedem("check", f"demos/scenes/{name}")
    assert r.returncode == 0, r.stderr
    assert r.stdout.splitlines()[1].startswith("model: ")


def test_toml_round_trip_keeps_every_value(tmp_path):
    d = dam_break()
    d["boundary"]["odd tag \"q\""] = {"kind": "outlet", "p": 101325.0}  # quoted key
    d["numerics"]["petsc"] = {"pressure": {"ksp_type": "cg", "pc_type": "hypre",
                                           "ksp_rtol": 1e-10, "ksp_monitor": True}}
    d["time"]["dt"] = 2.5e-4
    d["phases"]["initial"] = {"kind": "expression", "expression": "where(x < 0.1, 1.0, 0.0)"}
    d["bodies"][0]["velocity"] = [0.1, -0.2]
    d["bodies"][0]["orientation"] = [0.9, 0.0, 0.0, 0.1]
    d["domain"]["params"]["refine"] = [{"kind": "box", "lo": [0.3, 0.0], "hi": [0.5, 0.2],
                                        "h": 0.005}]
    s = Scene.from_dict(d)
    text = s.to_toml()
    back = Scene.from_toml(text)
    assert back == s
    assert back.to_toml() == text  # stable
    assert back.boundary["odd tag \"q\""].p == 101325.0
    assert back.numerics.petsc["pressure"]["ksp_monitor"] is True
    # every field of the dataclasses is written except the empty defaults
    p = tmp_path / "s.toml"
    p.write_text(text)
    assert Scene.from_toml(p) == s and Scene.from_toml(p).base == str(tmp_path)


def test_python_scene_with_wrong_type_fails_validation():
    s = Scene.from_dict(dam_break())
    bad = sc.dataclasses.replace(s, time=sc.Time(end="1"))
    with pytest.raises(SceneError, match=r"^time.end: expected a number"):
        bad.validate()


def test_good_scenes_validate_and_say_what_they_build():
    dam = Scene.from_dict(dam_break()).validate()
    m = dam.model()
    assert m.startswith("model: 2-D planar") and "two-phase VOF" in m
    assert "DEM 1 clump (1 disc," in m
    assert "hint" not in m
    site = Scene.from_dict(reservoir()).validate()
    m = site.model()
    assert "3-D" in m and "two-phase VOF" in m and "DEM 2 clumps (12 spheres" in m
    # a 3-D water/air scene solves with the block preconditioner, a 2-D one by its size
    assert "Schur block preconditioner" in m and "a new LU each step" in dam.model()
    lu = Scene.from_dict(edit(reservoir(), "numerics.linear_solver", "lu")).validate()
    assert "a new LU each step" in lu.model()
    sphere = Scene.from_dict(falling_sphere_3d()).validate()
    m = sphere.model()
    assert "one phase (water), no VOF" in m and "DEM 1 clump (1 sphere," in m
    assert "hint: every body and the flow lie on the vertical axis" in m
    assert "axisymmetric" in m and len(m.splitlines()) == 1


def test_convection_auto_is_advective_with_a_velocity_inlet_only():
    """fedem.fluid.ipcs: the Temam term destabilises a through-flow, so "auto" drops it
    when a boundary lets fluid in; a closed tank keeps the energy-neutral skew form."""
    tank = Scene.from_dict(falling_sphere_3d()).validate()
    assert tank.convection() == "skew" and "IPCS P2/P1 (skew convection)" in tank.model()
    inlet = edit(falling_sphere_3d(), "boundary.bottom",
                 {"kind": "velocity_inlet", "value": [0.0, 0.0, 0.01]})
    inlet = edit(inlet, "boundary.top", {"kind": "outlet"})
    s = Scene.from_dict(inlet).validate()
    assert s.convection() == "advective" and "(advective convection)" in s.model()
    forced = Scene.from_dict(edit(inlet, "numerics.convection", "skew")).validate()
    assert forced.convection() == "skew"
    from fedem.fluid import ipcs

    assert set(sc.CONVECTIONS) == {"auto"} | ipcs.CONVECTION  # the scene offers the solver's


def test_cheaper_hints_only_when_they_apply():
    off_axis = edit(falling_sphere_3d(), "bodies[0].placement",
                    {"kind": "list", "positions": [[0.03, 0.05, 0.2], [0.07, 0.05, 0.2]]})
    assert "hint" not in Scene.from_dict(off_axis).validate().model()
    slab = edit(edit(falling_sphere_3d(), "bodies", delete=True), "phases.initial",
                {"kind": "level", "level": 0.2})
    slab = edit(slab, "output.fields", ["u", "p", "alpha"])
    assert "mode = \"planar\"" in Scene.from_dict(slab).validate().model()
    full = edit(dam_break(), "phases.initial", {"kind": "level", "level": 0.5})
    assert "drop phases.initial" in Scene.from_dict(full).validate().model()


def test_suggested_fixes_make_the_scene_valid():
    """The numbers a message proposes are enough: apply them and it validates."""
    import re

    def check(path, value, base=dam_break):
        return Scene.from_dict(edit(base(), path, value)).validate()

    with pytest.raises(SceneError) as e:
        check("numerics.dem_substeps", 2, dry_grains)
    n = int(re.search(r"dem_substeps >= (\d+)", e.value.message).group(1))
    check("numerics.dem_substeps", n, dry_grains)
    with pytest.raises(SceneError, match="critical step"):
        check("numerics.dem_substeps", n - 1, dry_grains)
    check("numerics.dem_substeps", 2)  # with a fluid the coupling picks its sub-steps
    with pytest.raises(SceneError) as e:
        check("domain.params.h", 0.03)
    h = float(re.search(r"use h <= ([0-9.e-]+) m", e.value.message).group(1))
    check("domain.params.h", h)


def test_random_packing_is_reproducible_inside_and_apart():
    d = two_bodies()
    d["bodies"][1]["placement"]["count"] = 8
    d["bodies"][1]["placement"]["random_orientation"] = True
    s = Scene.from_dict(d).validate()
    cs, _, keys = s.clumps()
    again, _, _ = Scene.from_dict(d).clumps()
    assert cs.n_clumps == 9 and keys[1] == "bodies[1].placement.region"
    assert np.array_equal(cs.x, again.x) and np.array_equal(cs.q, again.q)
    other = edit(d, "bodies[1].placement.seed", 2)
    assert not np.array_equal(Scene.from_dict(other).clumps()[0].x, cs.x)
    x = cs.x[1:, :2]
    rb = cs.templates[1].r_bound
    assert np.all(x >= np.array([0.2, 0.005]) + rb) and np.all(x <= np.array([0.58, 0.3]) - rb)
    gaps = np.linalg.norm(x[:, None] - x[None], axis=-1) + 3 * np.eye(len(x))
    assert gaps.min() >= 2 * rb
    assert np.allclose(cs.q[1:, 1:3], 0) and not np.allclose(cs.q[1:, 3], 0)  # about z


def test_lattice_places_counts_at_spacing():
    d = edit(dam_break(), "bodies[0].placement",
             {"kind": "lattice", "origin": [0.3, 0.05], "counts": [3, 2], "spacing": [0.05, 0.06]})
    cs = Scene.from_dict(d).validate().clumps()[0]
    assert cs.n_clumps == 6
    assert np.allclose(np.unique(cs.x[:, 0]), [0.3, 0.35, 0.4])
    assert np.allclose(np.unique(cs.x[:, 1]), [0.05, 0.11])


def test_tables_match_the_builder_and_template_signatures():
    from fedem.dem import clumps
    from fedem.mesh import builders

    for name, spec in sc.BUILDERS.items():
        sig = inspect.signature(getattr(builders, name)).parameters
        params = {k: p for k, p in sig.items() if k not in ("comm", "axisymmetric")}
        # every builder argument has a kind here (a table entry ahead of a builder
        # change landing is tolerated; one missing is not)
        assert set(params) <= set(spec), name
        assert {k for k, (_, req) in spec.items() if req} == \
            {k for k, p in params.items() if p.default is inspect.Parameter.empty}, name
    for name, spec in sc.TEMPLATES.items():
        sig = inspect.signature(getattr(clumps, sc._TEMPLATE_FUNCS[name])).parameters
        params = {k: p for k, p in sig.items() if k not in ("dim", "n_rays")}
        assert set(spec) == set(params), name


@pytest.mark.parametrize("builder, params, mode", [
    ("tank", {"size": [1.0, 0.5], "h": 0.25}, "planar"),
    ("tank", {"size": [1.0, 0.4, 0.5], "h": 0.25}, "3d"),
    ("flume", {"length": 2.0, "height": 0.6, "ramp_angle": 30.0, "ramp_length": 1.0,
               "h": 0.2}, "planar"),
    ("flume", {"length": 2.0, "height": 0.5, "ramp_angle": 30.0, "ramp_length": 0.9,
               "width": 0.3, "h": 0.2}, "3d"),
])
def test_builder_geometry_has_the_tags_and_extent_of_the_built_mesh(builder, params, mode):
    """The analytic geometry validation uses agrees with what the builder meshes."""
    from fedem.mesh import builders

    s = Scene.from_dict({"domain": {"builder": builder, "params": params, "mode": mode},
                         "time": {"end": 1.0}})
    geo = sc.geometry(s)
    dom = getattr(builders, builder)(**s.builder_kwargs())
    assert set(geo.tags) == set(dom.facet_names)
    x = dom.mesh.geometry.x[:, : dom.gdim]
    assert np.allclose(geo.lo, x.min(axis=0), atol=1e-9)
    assert np.allclose(geo.hi, x.max(axis=0), atol=1e-9)
    mid = dom.mesh.geometry.x.mean(axis=0)
    assert geo.inside(mid[None])[0] and not geo.inside((mid + 10.0)[None])[0]


def test_file_tags_come_from_gmsh_physical_names():
    geo = sc.geometry(Scene.from_dict(reservoir()))
    assert set(geo.tags) == {"top", "bank", "bed", "side_front", "side_back", "far_end"}
    assert geo.gdim == 3 and np.allclose(geo.hi, [6.0, 3.0, 1.2])


def test_mesh_file_paths_are_read_from_the_scene_directory(tmp_path):
    import shutil

    (tmp_path / "site").mkdir()
    shutil.copy(SITE, tmp_path / "site" / "reservoir.geo")
    d = edit(reservoir(), "domain.file", "reservoir.geo")
    (tmp_path / "site" / "scene.toml").write_text(sc.dumps_toml(d))
    r = fedem("check", "site/scene.toml", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    assert "model: 3-D" in r.stdout and "2 clumps" in r.stdout


def test_expressions_evaluate_with_numpy_and_nothing_else():
    pts = {"x": np.array([0.1, 0.3, 0.1]), "y": np.array([0.05, 0.05, 0.2]), "z": np.zeros(3)}
    a = sc.evaluate("(x < 0.2) & (y < 0.1)", "k", pts)
    assert list(a) == [1.0, 0.0, 0.0]
    assert np.allclose(sc.evaluate("0.5 * (1 + tanh((0.1 - y) / 0.01))", "k", pts)[[0, 2]],
                       [0.5 * (1 + np.tanh(5.0)), 0.5 * (1 + np.tanh(-10.0))])
    for bad, words in (("x.__class__", "attributes"), ("open('f')", "unknown name 'open'"),
                       ("x <", "not an expression")):
        with pytest.raises(SceneError, match=words):
            sc.evaluate(bad, "phases.initial.expression", pts)
