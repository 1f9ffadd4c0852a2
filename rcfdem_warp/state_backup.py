"""The last good state of a stepper: a device copy of its state arrays, taken at the health checks and
put back when a run fails (the stepper protocol's save_state / restore_state)."""

from __future__ import annotations

import warp as wp

__all__ = ["StateBackup"]


class StateBackup:
    """Device copies of named arrays, allocated at the first save (outside any captured step)."""

    def __init__(self):
        self.arrays: dict | None = None

    def save(self, arrays: dict) -> None:
        if self.arrays is None:
            self.arrays = {k: wp.empty_like(a) for k, a in arrays.items()}
        for k, a in arrays.items():
            wp.copy(self.arrays[k], a)

    def restore(self, arrays: dict) -> bool:
        """Copy the saved arrays back; False if nothing was saved yet."""
        if self.arrays is None:
            return False
        for k, a in arrays.items():
            wp.copy(a, self.arrays[k])
        return True
