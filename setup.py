"""Builds abte_dsl, compiling the evolution's hot path (``abte_dsl/compiled.py`` names the modules) with
Cython. Where that cannot be done (no C compiler, no Python headers, no Cython), the build says so and the
package is plain Python, with the same results, only slower. Everything else is in ``pyproject.toml``."""

import importlib.util
import os
import sys
from pathlib import Path

from setuptools import setup
from setuptools.command.build_ext import build_ext

HERE = Path(__file__).resolve().parent


def compiled_modules() -> tuple[str, ...]:
    spec = importlib.util.spec_from_file_location("abte_compiled", HERE / "abte_dsl" / "compiled.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module.MODULES


def extensions() -> list:
    try:
        from Cython.Build import cythonize
        from setuptools import Extension
    except ImportError as error:
        print(f"abte_dsl: {error}; the package stays plain Python (same results, slower)", file=sys.stderr)
        return []
    modules = [Extension(m, [m.replace(".", "/") + ".py"], extra_compile_args=["-O2", "-g0"])
               for m in compiled_modules()]
    # annotation_typing off: the annotations are Python's (a list-typed name may be given a tuple)
    return cythonize(modules, build_dir="build/cython", nthreads=os.cpu_count() or 1, quiet=True,
                     compiler_directives={"language_level": 3, "annotation_typing": False})


class OptionalBuildExt(build_ext):
    """build_ext on all cores, leaving a module plain Python when it does not compile."""

    def finalize_options(self):
        super().finalize_options()
        if self.parallel is None:
            self.parallel = os.cpu_count() or 1

    def run(self):
        try:
            super().run()
        except Exception as error:  # no compiler at all: setuptools fails before any module
            self._plain("the compiled core", error)

    def build_extension(self, ext):
        try:
            super().build_extension(ext)
        except Exception as error:
            self._plain(ext.name, error)

    def _plain(self, what: str, error: Exception) -> None:
        print(f"abte_dsl: {what} was not compiled ({error}); it stays plain Python (same results, slower)",
              file=sys.stderr)


setup(ext_modules=extensions(), cmdclass={"build_ext": OptionalBuildExt})
