"""The optional compiled parts; everything else is in pyproject.toml.

- musclerun/_steploop.c, the step loop's control periods (musclerun.steploop), built
  against the headers of the mujoco package (a build requirement);
- musclerun/_tfencode.c, the /tf messages of the log's 3D scene (musclerun.scene).

Without a C compiler the build leaves them out and musclerun runs its Python step loop
and encoder, which give the same results.
"""

import os

from setuptools import Extension, setup


def _mujoco_include() -> list[str]:
    try:
        import mujoco
    except ImportError:
        return []
    return [os.path.join(os.path.dirname(mujoco.__file__), "include")]


# IEEE arithmetic exactly as written: no fused multiply-add, no fast math
FLAGS = ["-O2", "-ffp-contract=off", "-fno-fast-math"]
include = _mujoco_include()
extensions = [
    Extension(
        "musclerun._tfencode", ["musclerun/_tfencode.c"], extra_compile_args=FLAGS, optional=True
    )
]
if include:
    extensions.append(
        Extension(
            "musclerun._steploop",
            ["musclerun/_steploop.c"],
            include_dirs=include,
            extra_compile_args=FLAGS,
            optional=True,
        )
    )
setup(ext_modules=extensions)
