"""Fields for ParaView: u, p (as P1) and alpha, beta (DG0, cell values) per output time.

One file per kind of space, because VTX (DOLFINx >= 0.9 with ADIOS2) takes only
functions of one element per file: ``flow_SSS`` holds u and p interpolated to
P1 (XDMF on DOLFINx 0.5 would otherwise write a P2 field's vertex values
silently, and 0.9 refuses it), ``phase_SSS`` the DG0 alpha and beta. SSS is
the run segment: a restarted run writes new files (000, 001, ...) rather than
appending to a file it cannot truncate; ParaView opens each as a time series.
The writer itself is :func:`fedem._dolfinx.field_writer` (XDMF or VTX).
Collective: every rank calls write().
"""

from __future__ import annotations

from pathlib import Path

from .. import _dolfinx as dfx

P1_FIELDS = ("u", "p")
DG0_FIELDS = ("alpha", "beta")


class FieldWriter:
    """Writes the requested fields of a run. functions: {name: dolfinx Function}
    among u (vector), p, alpha, beta; names: the ones to write (scene
    output.fields); directory: where flow_SSS / phase_SSS go; segment: SSS."""

    def __init__(self, directory, msh, functions: dict, names, segment: int = 0):
        from dolfinx import fem

        self.dir = Path(directory)
        if msh.comm.rank == 0:
            self.dir.mkdir(parents=True, exist_ok=True)
        msh.comm.Barrier()
        gdim = msh.geometry.dim
        self._p1 = []  # (target P1 function, source)
        self.writers = []
        p1 = []
        for name in (n for n in P1_FIELDS if n in names):
            src = functions[name]
            shape = (gdim,) if src.ufl_shape else None
            V1 = dfx.function_space(msh, "Lagrange", 1, shape)
            out = fem.Function(V1, name=name)
            self._p1.append((out, src))
            p1.append(out)
        dg0 = [functions[n] for n in DG0_FIELDS if n in names]
        for tag, funcs in (("flow", p1), ("phase", dg0)):
            if funcs:
                path = self.dir / f"{tag}_{segment:03d}.xdmf"
                self.writers.append(dfx.field_writer(msh.comm, str(path), msh, funcs))

    def write(self, t: float) -> None:
        """Write every field at time t (s)."""
        for out, src in self._p1:
            out.interpolate(src)
            out.x.scatter_forward()
        for w in self.writers:
            w.write(t)

    def close(self) -> None:
        for w in self.writers:
            w.close()
        self.writers = []
