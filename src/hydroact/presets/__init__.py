"""The bundled presets: the TOML files beside this module, found by name.

Kept apart from :mod:`hydroact.config` (which builds actuators and imports NumPy) so
that listing or locating a preset costs no more than reading a directory.
"""

from __future__ import annotations

import difflib
import tomllib
from importlib import resources
from pathlib import Path

from ..errors import ConfigError

__all__ = ["preset_names", "preset_path", "preset_source"]


def preset_names() -> list[str]:
    """Names of the bundled presets (``default``, ``robot_joint``, ...), sorted."""
    base = resources.files(__name__)
    return sorted(p.name[:-5] for p in base.iterdir() if p.name.endswith(".toml"))


def preset_path(name: str) -> Path:
    """File of the bundled preset ``name``; :class:`~hydroact.errors.ConfigError` if there is none.

    Parameters
    ----------
    name : str
        Preset name, e.g. ``"default"``.
    """
    names = preset_names()
    if name not in names:
        close = difflib.get_close_matches(name, names, n=1, cutoff=0.6)
        hint = f"; did you mean {close[0]!r}?" if close else ""
        raise ConfigError(f"unknown preset {name!r}{hint}; available: {', '.join(names)}")
    return Path(str(resources.files(__name__).joinpath(f"{name}.toml")))


def preset_source(name: str) -> str:
    """The ``source`` note of a bundled preset (where its values come from).

    Parameters
    ----------
    name : str
        Preset name.
    """
    doc = tomllib.loads(preset_path(name).read_text(encoding="utf-8"))
    return str(doc.get("source", ""))
