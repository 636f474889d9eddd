"""LIGGGHTS peer: LIGGGHTS 3.8.0 (Debian package ``liggghts``), one process.

The DEM benchmarks and demos hand LIGGGHTS the same particles (a data file
of ids, diameters, densities and positions), the same walls (an ASCII STL of
the same triangles) and the same contact model, and read back its "Loop
time" and a final dump (id x y z vx vy vz). The material is written as the
``property/global`` fixes of a Hertz-Mindlin pair style with tangential
history (``model hertz tangential history``, the law of fedem.dem.contact)
and, when mu_r > 0, the constant directional rolling torque
(``rolling_friction cdt``, fedem's rolling resistance). Runs happen in a
temporary directory; nothing is kept but what is returned.
"""

from __future__ import annotations

import os
import re
import resource
import shutil
import subprocess
import tempfile
from pathlib import Path

import numpy as np

HEADER = """\
atom_style granular
atom_modify map array
boundary f f f
newton off
communicate single vel yes
units si
read_data data.in
neighbor {skin!r} bin
neigh_modify delay 0
"""


def ensure() -> str:
    """Path of the liggghts executable, installing the Debian package if missing."""
    exe = shutil.which("liggghts")
    if exe:
        return exe
    cmd = ["apt-get", "install", "-y", "--no-install-recommends", "liggghts"]
    if subprocess.call(cmd) != 0:
        subprocess.check_call(["apt-get", "update"])
        subprocess.check_call(cmd)
    return shutil.which("liggghts")


def model(E: float, nu: float, e: float, mu: float, mu_r: float = 0.0) -> tuple[str, str]:
    """(material fixes, model keywords) of one atom type and its walls: Young's
    modulus E Pa, Poisson's ratio nu, restitution e, friction mu, rolling
    resistance mu_r (0: none)."""
    fixes = [f"fix m1 all property/global youngsModulus peratomtype {E!r}",
             f"fix m2 all property/global poissonsRatio peratomtype {nu!r}",
             f"fix m3 all property/global coefficientRestitution peratomtypepair 1 {e!r}",
             f"fix m4 all property/global coefficientFriction peratomtypepair 1 {mu!r}"]
    keys = "model hertz tangential history"
    if mu_r > 0:
        fixes.append(f"fix m5 all property/global coefficientRollingFriction "
                     f"peratomtypepair 1 {mu_r!r}")
        keys += " rolling_friction cdt"
    return "\n".join(fixes) + "\n", keys


def write_stl(path: Path, V, F, name: str = "walls"):
    """ASCII STL of triangles F (nf, 3) on vertices V (nv, 3) m."""
    lines = [f"solid {name}"]
    for f in F:
        a, b, c = V[f]
        n = np.cross(b - a, c - a)
        n /= np.linalg.norm(n)
        lines += [f"facet normal {n[0]:.17g} {n[1]:.17g} {n[2]:.17g}", "outer loop"]
        lines += [f"vertex {p[0]:.17g} {p[1]:.17g} {p[2]:.17g}" for p in (a, b, c)]
        lines += ["endloop", "endfacet"]
    path.write_text("\n".join(lines + [f"endsolid {name}"]) + "\n")


def write_data(path: Path, x, radius, density: float, lo, hi, v=None):
    """LIGGGHTS data file: spheres at x (n, 3) m with radii (n,) m, one density
    kg/m^3, optional velocities (n, 3) m/s, in the box [lo, hi] (3,) m."""
    n = len(x)
    hdr = ["fedem particles", "", f"{n} atoms", "1 atom types",
           f"{lo[0]!r} {hi[0]!r} xlo xhi", f"{lo[1]!r} {hi[1]!r} ylo yhi",
           f"{lo[2]!r} {hi[2]!r} zlo zhi", "", "Atoms", ""]
    rows = [f"{i + 1} 1 {2 * radius[i]!r} {density!r} {p[0]!r} {p[1]!r} {p[2]!r}"
            for i, p in enumerate(x)]
    if v is not None:
        rows += ["", "Velocities", ""]
        rows += [f"{i + 1} {u[0]!r} {u[1]!r} {u[2]!r} 0.0 0.0 0.0" for i, u in enumerate(v)]
    path.write_text("\n".join(hdr + rows) + "\n")


def run(script: str, files: dict, exe: str | None = None, timeout: float = 3600) -> dict:
    """Run an input script (the particles in data.in, walls as files) in a
    temporary directory; it must end with ``write_dump all custom final.dump
    id x y z vx vy vz``. files: {name: writer(path)}. Returns loop_s (the sum
    of its "Loop time" lines, s), steps, atoms (at the end), process_cpu_s
    (the whole process, set-up included), dump (n, 7) sorted by id, log."""
    exe = exe or ensure()
    with tempfile.TemporaryDirectory(prefix="fedem_liggghts_") as tmp:
        tmp = Path(tmp)
        for name, write in files.items():
            write(tmp / name)
        (tmp / "in.run").write_text(script)
        env = {k: v for k, v in os.environ.items()
               if not k.startswith(("OMPI_", "PMIX_", "PRTE_", "OPAL_"))}
        ru0 = resource.getrusage(resource.RUSAGE_CHILDREN)
        res = subprocess.run([exe, "-in", "in.run", "-log", "log.run", "-screen", "screen.run",
                              "-nocite"], cwd=tmp, env=env, capture_output=True, text=True,
                             stdin=subprocess.DEVNULL, timeout=timeout)
        ru1 = resource.getrusage(resource.RUSAGE_CHILDREN)
        log = (tmp / "log.run").read_text() if (tmp / "log.run").exists() else ""
        loops = re.findall(r"Loop time of ([0-9.eE+-]+) on (\d+) procs for (\d+) steps with "
                           r"(\d+) atoms", log)
        if res.returncode != 0 or not loops or not (tmp / "final.dump").exists():
            raise RuntimeError(f"LIGGGHTS failed ({res.returncode}):\n{log[-3000:]}\n"
                               f"{res.stdout[-2000:]}\n{res.stderr[-2000:]}")
        dump = np.loadtxt(tmp / "final.dump", skiprows=9, ndmin=2)
    cpu = (ru1.ru_utime - ru0.ru_utime) + (ru1.ru_stime - ru0.ru_stime)
    return {"loop_s": sum(float(m[0]) for m in loops), "steps": sum(int(m[2]) for m in loops),
            "atoms": int(loops[-1][3]), "process_cpu_s": round(cpu, 3),
            "dump": dump[np.argsort(dump[:, 0])], "log": log}
