"""The optional compiled parts and the bundled examples; everything else is in pyproject.toml.

- musclerun/_steploop.c, the step loop's control periods (musclerun.steploop), built
  against the headers of the mujoco package (a build requirement);
- musclerun/_tfencode.c, the /tf messages of the log's 3D scene (musclerun.scene).

Without a C compiler the build leaves them out and musclerun runs its Python step loop
and encoder, which give the same results. The step loop includes ``neuron_parameters.h``,
written here from the declaration of the neuron's parameters
(musclerun/neuron_parameters.py) into build/generated/. Each extension is compiled with
the SHA-256 of its sources (musclerun.extensions.SOURCES; ``MUSCLERUN_SOURCE_SHA256``,
exported as the module's ``SOURCE_SHA256``): where the sources lie beside the package,
musclerun refuses a build of another version of them (musclerun.extensions). After an
edit to a source, rebuild in place with ``python setup.py build_ext --inplace --force``
(``make venv`` does it too; ``--force``: the build is not skipped when the module file is
as new as its edited source).

The build also copies the repository's example models and experiments into the package, as
musclerun/_bundled/models and musclerun/_bundled/experiments (read by musclerun.examples:
``musclerun examples -o DIR``); the repository keeps them where they are. An editable
install reads the repository's folders instead.
"""

import os
import runpy
from pathlib import Path

from setuptools import Extension, setup
from setuptools.command.build_py import build_py

HERE = Path(__file__).resolve().parent
# standard-library modules of the package, read without importing musclerun
EXTENSIONS = runpy.run_path(str(HERE / "musclerun" / "extensions.py"))
NEURON_PARAMETERS = runpy.run_path(str(HERE / "musclerun" / "neuron_parameters.py"))
GENERATED = HERE / "build" / "generated"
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


def _generated_headers() -> str:
    """build/generated/neuron_parameters.h from the declaration; returns the folder."""
    GENERATED.mkdir(parents=True, exist_ok=True)
    header = GENERATED / NEURON_PARAMETERS["HEADER"]
    text = NEURON_PARAMETERS["c_header"]()
    if not header.is_file() or header.read_text() != text:
        header.write_text(text)
    return str(GENERATED)


def _extension(name: str, include_dirs: list[str] | None = None) -> Extension:
    """musclerun.<name> from musclerun/<name>.c, compiled with the SHA-256 of its sources
    (musclerun.extensions compares it with the files' at import)."""
    sources = [HERE / "musclerun" / f for f in EXTENSIONS["SOURCES"][name]]
    digest = EXTENSIONS["source_sha256"](sources)
    return Extension(
        f"musclerun.{name}",
        [f"musclerun/{name}.c"],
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
    extensions.append(_extension("_steploop", [*include, _generated_headers()]))
setup(ext_modules=extensions, cmdclass={"build_py": BuildPyWithExamples})
