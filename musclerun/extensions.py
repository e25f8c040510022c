"""The optional compiled extensions, and whether a build is that of its C source.

``setup.py`` compiles each extension (``musclerun/_steploop.c``: the step loop's control
periods; ``musclerun/_tfencode.c``: the /tf messages) with the SHA-256 of its sources
(:data:`SOURCES`: its C file, and for the step loop the declaration of the neuron's
parameters that its header is written from), which the module exports as
``SOURCE_SHA256``. Where the source lies beside the package (a
source checkout, an editable install), :func:`load` refuses a module whose hash is not the
file's: it was built from another version of the source, and running it would test or
use code that is no longer there. The caller then runs its Python code instead and says
why (:func:`musclerun.steploop.compiled_status`, :func:`musclerun.scene.tf_encoder_status`).
An installed wheel carries no C source; its build is trusted.
"""

from __future__ import annotations

import hashlib
import importlib
import sys
from collections.abc import Sequence
from pathlib import Path
from types import ModuleType
from typing import NamedTuple

HASH_ATTRIBUTE = "SOURCE_SHA256"  # setup.py's MUSCLERUN_SOURCE_SHA256, exported by the module

# extension -> the files of musclerun/ it is built from (setup.py reads this too)
SOURCES: dict[str, tuple[str, ...]] = {
    "_steploop": ("_steploop.c", "neuron_parameters.py"),
    "_tfencode": ("_tfencode.c",),
}


class Loaded(NamedTuple):
    """An extension as :func:`load` found it: the module, or None and why not (``why``);
    ``stale`` when it is built but from another version of its C source."""

    module: ModuleType | None
    why: str
    stale: bool = False


def source_sha256(sources: Path | Sequence[Path]) -> str:
    """The SHA-256 of the files' bytes one after the other, in hex (what setup.py compiles
    into the extension)."""
    digest = hashlib.sha256()
    for source in [sources] if isinstance(sources, Path) else sources:
        digest.update(source.read_bytes())
    return digest.hexdigest()


def rebuild_command(package: Path) -> str:
    """How to rebuild the extensions of the source tree that holds ``package``."""
    build = f"{sys.executable} setup.py build_ext --inplace --force"
    return f"cd {package.parent} && {build} (or make venv)"


def mismatch(module: ModuleType, sources: Path | Sequence[Path]) -> str:
    """'' when ``module`` was built from ``sources`` as they are now (or they are absent:
    an installed wheel), else one line naming the files and the command that rebuilds it."""
    files = [sources] if isinstance(sources, Path) else list(sources)
    if not all(f.is_file() for f in files):
        return ""
    built = getattr(module, HASH_ATTRIBUTE, "")
    if built == source_sha256(files):
        return ""
    names = " or ".join(str(f) for f in files)
    if built:
        what = f"{names} changed since {module.__name__} was built"
    else:
        what = f"{module.__name__} was built without the hash of {names} (not by setup.py)"
    return f"{what}; rebuild it: {rebuild_command(files[0].parent)}"


def sources_of(module: ModuleType) -> list[Path]:
    """The sources that lie beside a compiled module where it was built in place:
    ``musclerun/_steploop.c`` and ``musclerun/neuron_parameters.py`` for
    ``musclerun/_steploop.cpython-311-x86_64-linux-gnu.so``."""
    folder = Path(module.__file__ or "").resolve().parent
    return [folder / name for name in SOURCES[module.__name__.rsplit(".")[-1]]]


def load(name: str) -> Loaded:
    """The extension ``musclerun.<name>`` (e.g. ``_steploop``) where it is built from its
    source as it is now; else no module and why not."""
    try:
        module = importlib.import_module(f"musclerun.{name}")
    except ImportError:
        return Loaded(None, f"the extension musclerun.{name} is not built (no C compiler?)")
    why = mismatch(module, sources_of(module))
    if why:
        return Loaded(None, why, stale=True)
    return Loaded(module, "")
