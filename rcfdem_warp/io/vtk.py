"""VTK output through pyvista: fields on the rectilinear grid (.vtr), bodies (.vtp polygons), markers
(.vtp points), and a ParaView .pvd collection of all of them per output time.

pyvista is imported lazily so that runs without VTK output (and the GPU machine, which has no
pyvista) do not need it.
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from xml.sax.saxutils import quoteattr

import numpy as np

from .atomic import atomic_path, write_text


@dataclass
class Snapshot:
    """Host data of one output time (see docs/notes/stepper-protocol.md)."""

    fields: dict[str, np.ndarray] | None = None  # name -> (nx, ny) cell-centre values, or (nx, ny, 2) vectors
    node_fields: dict[str, np.ndarray] = field(default_factory=dict)  # (nx + 1, ny + 1[, 2]) at the grid nodes
    x_faces: np.ndarray | None = None
    y_faces: np.ndarray | None = None
    bodies: list[np.ndarray] | None = None  # outline polygons (n_k, 2)
    body_data: dict[str, np.ndarray] = field(default_factory=dict)  # per body: (nbody,) or (nbody, 2)
    markers: np.ndarray | None = None  # (m, 2)
    marker_data: dict[str, np.ndarray] = field(default_factory=dict)  # per marker: (m,) or (m, 2)


def _pv():
    try:
        import pyvista as pv
    except ModuleNotFoundError as exc:  # pragma: no cover
        raise RuntimeError("VTK output needs pyvista (pip install pyvista)") from exc
    return pv


def _vec3(a: np.ndarray) -> np.ndarray:
    a = np.asarray(a, dtype=np.float64)
    if a.ndim == 2 and a.shape[1] == 2:
        return np.column_stack([a, np.zeros(len(a))])
    return a


def write_fields(path: str, snap: Snapshot) -> None:
    pv = _pv()
    grid = pv.RectilinearGrid(np.asarray(snap.x_faces, float), np.asarray(snap.y_faces, float), np.array([0.0]))
    for data, values in ((grid.cell_data, snap.fields), (grid.point_data, snap.node_fields)):
        for name, arr in values.items():
            a = np.asarray(arr)
            if a.ndim == 3:  # vector (n1, n2, 2) -> (n1 n2, 3) in VTK order (x fastest)
                comps = [a[..., k].ravel(order="F") for k in range(a.shape[2])]
                while len(comps) < 3:
                    comps.append(np.zeros_like(comps[0]))
                data[name] = np.column_stack(comps)
            else:
                data[name] = a.ravel(order="F")
    with atomic_path(path) as tmp:
        grid.save(tmp)


def write_bodies(path: str, snap: Snapshot) -> None:
    pv = _pv()
    pts, faces = [], []
    offset = 0
    for poly in snap.bodies:
        poly = np.asarray(poly, float)
        pts.append(_vec3(poly))
        faces.append(np.concatenate([[len(poly)], offset + np.arange(len(poly))]))
        offset += len(poly)
    mesh = pv.PolyData(np.vstack(pts), faces=np.concatenate(faces).astype(np.int64))
    for name, arr in snap.body_data.items():
        a = np.asarray(arr)
        mesh.cell_data[name] = _vec3(a) if a.ndim == 2 else a
    with atomic_path(path) as tmp:
        mesh.save(tmp)


def write_markers(path: str, snap: Snapshot) -> None:
    pv = _pv()
    mesh = pv.PolyData(_vec3(snap.markers))
    for name, arr in snap.marker_data.items():
        a = np.asarray(arr)
        mesh.point_data[name] = _vec3(a) if a.ndim == 2 else a
    with atomic_path(path) as tmp:
        mesh.save(tmp)


class VTKSeries:
    """Writes numbered VTK files per output time and keeps ``series.pvd`` up to date."""

    def __init__(self, directory: str):
        self.directory = directory
        self.entries: list[tuple[float, int, str]] = []  # (time, part, file)
        self.count = 0

    def write(self, t: float, snap: Snapshot) -> list[str]:
        k = self.count
        self.count += 1
        written = []
        part = 0
        if snap.fields is not None:
            name = f"fields_{k:06d}.vtr"
            write_fields(os.path.join(self.directory, name), snap)
            self.entries.append((t, part, name))
            written.append(name)
            part += 1
        if snap.bodies:
            name = f"bodies_{k:06d}.vtp"
            write_bodies(os.path.join(self.directory, name), snap)
            self.entries.append((t, part, name))
            written.append(name)
            part += 1
        if snap.markers is not None and len(snap.markers):
            name = f"markers_{k:06d}.vtp"
            write_markers(os.path.join(self.directory, name), snap)
            self.entries.append((t, part, name))
            written.append(name)
        self._write_pvd()
        return written

    def _write_pvd(self) -> None:
        lines = ['<?xml version="1.0"?>', '<VTKFile type="Collection" version="0.1" byte_order="LittleEndian">',
                 "  <Collection>"]
        for t, part, name in self.entries:
            lines.append(f'    <DataSet timestep="{t:.9g}" group="" part="{part}" file={quoteattr(name)}/>')
        lines += ["  </Collection>", "</VTKFile>", ""]
        write_text(os.path.join(self.directory, "series.pvd"), "\n".join(lines))
