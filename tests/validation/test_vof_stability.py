"""Stability where two-phase methods fail (issue #3), on the dam break of
benchmarks/vof_stability.py to T = 3: the default scheme stays stable and bounded
at density ratio 1000 at the CFL the benchmarks use (a/h = 8; the full sweep, CFL
0.1-2 x ratio 1-1000 x resolution x grad-div, is the benchmark's full level); on
a finer mesh at CFL 1 the BDF2 form outgrows the default grad-div constant and
stops with a message, a stronger one holds it; the consistent inertia (momentum
moved by the VOF's mass flux) holds at CFL 2 with or without grad-div; the schemes
known to fail stop with a message naming step, time and CFL instead of returning
garbage."""

import pytest

from benchmarks import vof_stability as vs


@pytest.mark.parametrize("cfl", [0.25, 0.5])
def test_default_scheme_is_stable_at_density_ratio_1000(cfl):
    """Measured (full map): Z(3) = 3.83 at both CFL; Martin & Moyce: Z(2.97) = 3.67
    (the simulation leads the experiment, see benchmarks.dam_break)."""
    r = vs.one(vs.DEFAULT, 1000, cfl, 2.5)
    print(r)
    assert r["stable"], r["message"]
    assert 3.6 < r["Z"] < 4.1
    assert abs(r["drift"]) < 1e-12


def test_grad_div_constant_holds_the_bdf2_form_at_cfl_1():
    """a/h = 12, CFL 1, ratio 1000: with c = 0.1 the velocity blows up as the front
    thins (measured: step 70, T = 2.96) and the run stops with a message; with
    c = 0.3 it reaches T = 3 with the front where the stable runs put it (3.97
    against 3.90 at CFL 0.25-0.5) and the volume to round-off."""
    weak = vs.one(vs.DEFAULT, 1000, 1.0, 2.5, cells_per_a=12, grad_div=0.1)
    strong = vs.one(vs.DEFAULT, 1000, 1.0, 2.5, cells_per_a=12, grad_div=0.3)
    print(weak, strong, sep="\n")
    assert not weak["stable"] and weak["message"].startswith("flow unstable at step")
    assert weak["T_reached"] > 2.0  # the collapse ran; the thin front set it off
    assert strong["stable"], strong["message"]
    assert 3.8 < strong["Z"] < 4.1 and abs(strong["drift"]) < 1e-12


@pytest.mark.parametrize("scheme, cells_per_a", [(vs.CONSISTENT, 12),
                                                 ("coupled consistent no grad-div, slip", 8)])
def test_consistent_inertia_holds_at_cfl_2(scheme, cells_per_a):
    """Ratio 1000, CFL 2, where the BDF2 form stops at CFL 1 already (test above):
    energy-stable for any density field, and without the brake of the energy form
    (fedem.vof.mass_flux). Measured: Z(3) = 4.19 (a/h 12, 35 steps) and 4.34 (a/h 8,
    no grad-div, 22 steps); its front leads the BDF2 runs' 3.8-4.0, as its Martin &
    Moyce error says (benchmarks.dam_break)."""
    r = vs.one(scheme, 1000, 2.0, 2.5, cells_per_a=cells_per_a)
    print(r)
    assert r["stable"], r["message"]
    assert 4.0 < r["Z"] < 4.5 and abs(r["drift"]) < 1e-12


@pytest.mark.parametrize("scheme", ["coupled bdf2 no grad-div, slip",
                                    "ipcs variable pressure, slip"])
def test_failing_schemes_stop_with_a_message(scheme):
    r = vs.one(scheme, 1000, 0.5, 2.5)
    print(r)
    assert not r["stable"]
    assert r["message"].startswith("flow unstable at step") and "CFL" in r["message"]
