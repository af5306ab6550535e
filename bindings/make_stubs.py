"""Writes the type stubs of the compiled module, pi2kcca/_core.pyi, so that IDEs and mypy see
its whole API (bindings/CMakeLists.txt runs this after building _core).

    python make_stubs.py PATH/TO/_core.so OUTPUT_DIR      # writes OUTPUT_DIR/pi2kcca/_core.pyi

pybind11-stubgen imports the module and reads the signatures pybind11 wrote into its
docstrings. It imports it as pi2kcca._core from a package holding only the module, so that
neither the package's Python code nor its dependencies (matplotlib) are needed at build time;
numpy is, for the array types in the signatures.
"""

import shutil
import sys
import tempfile
from pathlib import Path


def main() -> None:
    module_file, output_dir = sys.argv[1:3]
    with tempfile.TemporaryDirectory() as folder:
        package = Path(folder, "pi2kcca")
        package.mkdir()
        (package / "__init__.py").touch()
        shutil.copy(module_file, package)
        sys.path.insert(0, folder)
        import pybind11_stubgen

        # Arrays as Annotated[NDArray[float64], "[m, n]"]: valid types for mypy, with the shape
        # kept as a note.
        pybind11_stubgen.main(["pi2kcca._core", "-o", output_dir,
                               "--numpy-array-wrap-with-annotated"])
    if not Path(output_dir, "pi2kcca", "_core.pyi").is_file():
        sys.exit(f"make_stubs: pybind11-stubgen wrote no {output_dir}/pi2kcca/_core.pyi")


if __name__ == "__main__":
    main()
