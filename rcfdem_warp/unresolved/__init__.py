"""Unresolved CFD-DEM: particles seen by the fluid through a void fraction and the Di Felice drag law,
on the same scenes, DEM and outputs as the resolved mode (``coupling.method = "unresolved"``).
Method: docs/unresolved.md."""

from .settings import UnresolvedSettings

__all__ = ["UnresolvedSettings"]
