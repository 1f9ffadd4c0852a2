"""HDF5 time series of scalar (and per-body) diagnostics, with the scene stored as metadata.

Rows are kept in memory and the file is rewritten atomically on each flush (the series are small),
so a run that dies never leaves a half-written file.
"""

from __future__ import annotations

import json

import numpy as np

from .atomic import atomic_path


class TimeSeriesWriter:
    """Diagnostics rows (datasets at the top level, one row per diagnostics time) and per-step records
    (the group ``steps/``, one row per time step, from steppers that keep them on the device)."""

    def __init__(self, path: str, attributes: dict):
        self.path = path
        self.attributes = attributes
        self.rows: dict[str, list] = {}
        self.count = 0
        self.steps: dict[str, list[np.ndarray]] = {}
        self.probes: dict[str, dict] = {}  # name -> {"points": array, "rows": {column: [values]}}

    def add_probe_row(self, name: str, points, row: dict) -> None:
        """One sample of a probe (``time``, ``iteration`` and one array of point values per field)."""
        entry = self.probes.setdefault(name, {"points": np.asarray(points, float), "rows": {}})
        for key, value in row.items():
            entry["rows"].setdefault(key, []).append(np.asarray(value))

    def load(self, rows: int, steps: int, probe_rows: dict | None = None) -> None:
        """Continue an existing file (a resumed run): its first ``rows`` diagnostics rows and ``steps``
        per-step rows; anything written after the checkpoint is dropped."""
        import h5py

        with h5py.File(self.path, "r") as f:
            for key, ds in f.items():
                if isinstance(ds, h5py.Dataset):
                    self.rows[key] = list(ds[:rows])
            if "steps" in f:
                for key, ds in f["steps"].items():
                    self.steps[key] = [ds[:steps]]
            if "probes" in f:
                for name, g in f["probes"].items():
                    n = (probe_rows or {}).get(name, 0)
                    self.probes[name] = {"points": g.attrs["points"],
                                         "rows": {key: list(ds[:n]) for key, ds in g.items()}}
        self.count = rows

    def extend_steps(self, records: dict[str, np.ndarray]) -> None:
        """Append per-step records (equal-length arrays, one row per step)."""
        for key, values in records.items():
            self.steps.setdefault(key, []).append(np.asarray(values))

    def append(self, row: dict) -> None:
        for key in row:
            if key not in self.rows:
                self.rows[key] = [None] * self.count
        for key, values in self.rows.items():
            values.append(row.get(key))
        self.count += 1

    def _column(self, values: list) -> np.ndarray | None:
        present = [v for v in values if v is not None]
        if not present:
            return None
        proto = np.asarray(present[0])
        fill = np.full(proto.shape, np.nan) if proto.dtype.kind == "f" or proto.dtype.kind in "iub" else None
        out = [np.asarray(v) if v is not None else fill for v in values]
        try:
            return np.stack(out)
        except ValueError:  # shape changed between rows (e.g. bodies added): keep what matches the last row
            shape = np.asarray(values[-1]).shape
            return np.stack([o if o.shape == shape else np.full(shape, np.nan) for o in out])

    def flush(self) -> None:
        import h5py

        with atomic_path(self.path) as tmp:
            with h5py.File(tmp, "w") as f:
                for k, v in self.attributes.items():
                    f.attrs[k] = v if isinstance(v, (int, float, str)) else json.dumps(v)
                for key, values in self.rows.items():
                    col = self._column(values)
                    if col is not None:
                        f.create_dataset(key, data=col)
                if self.steps:
                    g = f.create_group("steps")
                    for key, chunks in self.steps.items():
                        g.create_dataset(key, data=np.concatenate(chunks))
                for name, entry in self.probes.items():
                    g = f.create_group(f"probes/{name}")
                    g.attrs["points"] = entry["points"]
                    for key, values in entry["rows"].items():
                        g.create_dataset(key, data=np.stack(values) if values else np.zeros(0))


def write_state(path: str, arrays: dict, attributes: dict) -> None:
    """Dump a full state (e.g. the last good state of a failed run) atomically."""
    import h5py

    with atomic_path(path) as tmp:
        with h5py.File(tmp, "w") as f:
            for k, v in attributes.items():
                f.attrs[k] = v if isinstance(v, (int, float, str)) else json.dumps(v)
            for k, v in arrays.items():
                f.create_dataset(k, data=np.asarray(v))
