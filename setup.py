"""The optional compiled step loop (musclerun/_steploop.c); everything else is in pyproject.toml.

The extension is built against the headers of the mujoco package (a build requirement).
Without a C compiler the build leaves it out and musclerun runs its Python step loop,
which gives the same results (musclerun.steploop).
"""

import os

from setuptools import Extension, setup


def _mujoco_include() -> list[str]:
    try:
        import mujoco
    except ImportError:
        return []
    return [os.path.join(os.path.dirname(mujoco.__file__), "include")]


include = _mujoco_include()
setup(
    ext_modules=[
        Extension(
            "musclerun._steploop",
            ["musclerun/_steploop.c"],
            include_dirs=include,
            # IEEE arithmetic exactly as written: no fused multiply-add, no fast math
            extra_compile_args=["-O2", "-ffp-contract=off", "-fno-fast-math"],
            optional=True,
        )
    ]
    if include
    else [],
)
