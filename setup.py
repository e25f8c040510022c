"""The optional compiled parts and the bundled examples; everything else is in pyproject.toml.

- musclerun/_steploop.c, the step loop's control periods (musclerun.steploop), built
  against the headers of the mujoco package (a build requirement);
- musclerun/_tfencode.c, the /tf messages of the log's 3D scene (musclerun.scene).

Without a C compiler the build leaves them out and musclerun runs its Python step loop
and encoder, which give the same results. Each is compiled with the SHA-256 of its source
(``MUSCLERUN_SOURCE_SHA256``, exported as the module's ``SOURCE_SHA256``): where the
source lies beside the package, musclerun refuses a build of another version of it
(musclerun.extensions). After an edit to a C source, rebuild in place with
``python setup.py build_ext --inplace --force`` (``make venv`` does it too; ``--force``:
the build is not skipped when the module file is as new as its edited source).

The build also copies the repository's example models and experiments into the package, as
musclerun/_bundled/models and musclerun/_bundled/experiments (read by musclerun.examples:
``musclerun examples -o DIR``); the repository keeps them where they are. An editable
install reads the repository's folders instead.
"""

import hashlib
import os
from pathlib import Path

from setuptools import Extension, setup
from setuptools.command.build_py import build_py

HERE = Path(__file__).resolve().parent
# folder -> the files of it that are bundled (musclerun.examples.SOURCE_PATTERNS, the same)
BUNDLED = {"models": ("*.xml", "generate.py"), "experiments": ("*.yaml",)}


class BuildPyWithExamples(build_py):
    """build_py, then the example models and experiments into musclerun/_bundled."""

    def run(self) -> None:
        super().run()
        if self.editable_mode:
            return
        for folder, patterns in BUNDLED.items():
            target = Path(self.build_lib) / "musclerun" / "_bundled" / folder
            self.mkpath(str(target))
            sources = sorted({s for p in patterns for s in (HERE / folder).glob(p)})
            if not sources:  # e.g. an sdist made without MANIFEST.in: no wheel without them
                raise FileNotFoundError(f"{HERE / folder}: no {', '.join(patterns)} to bundle")
            for source in sources:
                self.copy_file(str(source), str(target / source.name))


def _mujoco_include() -> list[str]:
    try:
        import mujoco
    except ImportError:
        return []
    return [os.path.join(os.path.dirname(mujoco.__file__), "include")]


def _extension(name: str, include_dirs: list[str] | None = None) -> Extension:
    """musclerun.<name> from musclerun/<name>.c, compiled with the source's SHA-256
    (musclerun.extensions compares it with the file's at import)."""
    source = f"musclerun/{name}.c"
    digest = hashlib.sha256((HERE / source).read_bytes()).hexdigest()
    return Extension(
        f"musclerun.{name}",
        [source],
        include_dirs=include_dirs or [],
        define_macros=[("MUSCLERUN_SOURCE_SHA256", f'"{digest}"')],
        extra_compile_args=FLAGS,
        optional=True,
    )


# IEEE arithmetic exactly as written: no fused multiply-add, no fast math
FLAGS = ["-O2", "-ffp-contract=off", "-fno-fast-math"]
include = _mujoco_include()
extensions = [_extension("_tfencode")]
if include:
    extensions.append(_extension("_steploop", include))
setup(ext_modules=extensions, cmdclass={"build_py": BuildPyWithExamples})
