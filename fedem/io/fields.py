"""Fields for ParaView: u, p (as P1) and alpha, beta (DG0, cell values) per output time.

One file per kind of space, because VTX (DOLFINx >= 0.9 with ADIOS2) takes only
functions of one element per file: ``flow_SSS`` holds u and p interpolated to
P1 (XDMF on DOLFINx 0.5 would otherwise write a P2 field's vertex values
silently, and 0.9 refuses it), ``phase_SSS`` the DG0 alpha and beta. SSS is
the run segment: a restarted run writes new files (000, 001, ...) rather than
appending to a file it cannot truncate. With XDMF (DOLFINx 0.5) ``flow.xdmf``
and ``phase.xdmf`` index the segments as one time series, rewritten at every
output (:func:`merge_segments`): a segment's outputs at or after the next
segment's first time (written after the checkpoint it restarted from) are left
out, so ParaView sees each time once. VTX (.bp, DOLFINx >= 0.9) has no such
index: open the segments one by one.
The writer itself is :func:`fedem._dolfinx.field_writer` (XDMF or VTX).
Collective: every rank calls write().
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from pathlib import Path

from .. import _dolfinx as dfx
from .atomic import write_text

XI = "http://www.w3.org/2001/XInclude"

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
        self.tags = []
        for tag, funcs in (("flow", p1), ("phase", dg0)):
            if funcs:
                path = self.dir / f"{tag}_{segment:03d}.xdmf"
                self.writers.append(dfx.field_writer(msh.comm, str(path), msh, funcs))
                self.tags.append(tag)
        self.rank0, self.segment = msh.comm.rank == 0, segment

    def write(self, t: float) -> None:
        """Write every field at time t (s), and (XDMF) the index of all segments."""
        for out, src in self._p1:
            out.interpolate(src)
            out.x.scatter_forward()
        for w in self.writers:
            w.write(t)
        if self.rank0:
            for tag in self.tags:
                merge_segments(self.dir, tag, last=self.segment)

    def close(self) -> None:
        for w in self.writers:
            w.close()
        self.writers = []


def merge_segments(directory, tag: str, last: int | None = None) -> Path | None:
    """Write directory/<tag>.xdmf: the time series of the XDMF segments
    <tag>_000.xdmf, <tag>_001.xdmf, ... up to segment `last` (a new run in an old
    output directory leaves the old run's later segments out) as one, each output
    time once (a segment's outputs from the next segment's first time on are
    dropped) and each on its own segment's mesh and HDF5 data (referenced, not
    copied). None (and nothing written) where the segments are not XDMF (VTX)."""
    d = Path(directory)
    files = sorted(f for f in d.glob(f"{tag}_[0-9][0-9][0-9].xdmf")
                   if last is None or int(f.stem[-3:]) <= last)
    if not files:
        return None
    segments = []  # (mesh Grid, {name: [(t, Grid), ...]}) per segment
    for f in files:
        dom = ET.parse(f).getroot().find("Domain")
        grids = dom.findall("Grid")
        mesh = next(g for g in grids if g.get("GridType") == "Uniform")
        series = {g.get("Name"): [(float(c.find("Time").get("Value")), c)
                                  for c in g.findall("Grid")]
                  for g in grids if g.get("CollectionType") == "Temporal"}
        segments.append((mesh, series))
    ET.register_namespace("xi", XI)
    root = ET.Element("Xdmf", {"Version": "3.0"})
    out_dom = ET.SubElement(root, "Domain")
    names = []
    for k, (mesh, series) in enumerate(segments):
        mesh.set("Name", f"mesh_{k:03d}")
        out_dom.append(mesh)
        names += [n for n in series if n not in names]
    for name in names:
        coll = ET.SubElement(out_dom, "Grid", {"Name": name, "GridType": "Collection",
                                                "CollectionType": "Temporal"})
        for k, (_, series) in enumerate(segments):
            nxt = [t for t, _ in segments[k + 1][1].get(name, [])] if k + 1 < len(segments) \
                else []
            stop = nxt[0] if nxt else float("inf")
            for t, g in series.get(name, []):
                if t >= stop:
                    continue
                for inc in g.findall(f"{{{XI}}}include"):
                    inc.set("xpointer", f"xpointer(/Xdmf/Domain/Grid[@Name='mesh_{k:03d}']"
                                        "/*[self::Topology or self::Geometry])")
                coll.append(g)
    ET.indent(root, "  ")
    path = d / f"{tag}.xdmf"
    write_text(path, '<?xml version="1.0"?>\n' + ET.tostring(root, encoding="unicode") + "\n")
    return path
