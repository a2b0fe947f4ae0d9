"""Data files that ship inside the ``offboard`` package, found by name."""

from __future__ import annotations

from importlib import resources
from pathlib import Path


def shipped_names(folder: str) -> list[str]:
    """Names (without ``.toml``) of the TOML files in ``offboard/<folder>``."""
    root = resources.files("offboard").joinpath(*folder.split("/"))
    return sorted(p.name[:-5] for p in root.iterdir() if p.name.endswith(".toml"))


def find_file(name_or_path: str | Path, folder: str) -> Path | None:
    """An existing file as given, else the shipped ``folder/<name>.toml``, else None.

    Only a bare name (no directory part) means a shipped file, so a mistyped
    path is never silently replaced by a shipped one.
    """
    path = Path(name_or_path)
    if path.is_file():
        return path
    shipped = resources.files("offboard").joinpath(
        *folder.split("/"), f"{path.stem}.toml"
    )
    bare = path.parent == Path(".")
    if bare and path.suffix in ("", ".toml") and shipped.is_file():
        return Path(str(shipped))
    return None
