cmake_minimum_required(VERSION 3.18)

# The name and version are written once, in pyproject.toml. scikit-build-core passes them in;
# a plain CMake build reads them from the file so that both builds agree.
if(DEFINED SKBUILD_PROJECT_VERSION)
  set(PI2KCCA_VERSION "${SKBUILD_PROJECT_VERSION}")
else()
  file(READ "${CMAKE_CURRENT_SOURCE_DIR}/pyproject.toml" _pyproject)
  string(REGEX MATCH "\nversion = \"([0-9]+\\.[0-9]+\\.[0-9]+)\"" _match "${_pyproject}")
  set(PI2KCCA_VERSION "${CMAKE_MATCH_1}")
endif()

project(pi2kcca VERSION ${PI2KCCA_VERSION} LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

option(PI2KCCA_BUILD_TESTS "Build the gtest executable" ON)
option(PI2KCCA_BUILD_APPS "Build the standalone demo binary" ON)
option(PI2KCCA_BUILD_BENCHMARKS "Build the C++ benchmark binary" ON)
# The Python module is built when scikit-build-core drives the build (it defines SKBUILD),
# or on request for a developer build.
option(PI2KCCA_BUILD_PYTHON "Build the pybind11 module" OFF)
# PI2KCCA_WHEEL_TESTS (OFF) adds the gtest suite to that build: scripts/test.sh sets it, so that
# CI compiles the Release core once for the package, the demo and the C++ tests.
option(PI2KCCA_WHEEL_TESTS "Build the gtest executable in the scikit-build-core build too" OFF)
if(DEFINED SKBUILD)
  set(PI2KCCA_BUILD_PYTHON ON)
  set(PI2KCCA_BUILD_TESTS ${PI2KCCA_WHEEL_TESTS})
  # The demo comes with the package (.venv/bin/pi2kcca_demo), from the same build of the core.
  set(PI2KCCA_BUILD_APPS ON)
  set(PI2KCCA_BUILD_BENCHMARKS OFF)
endif()

# AddressSanitizer + UndefinedBehaviorSanitizer for every target below (core, tests, demo,
# Python module): out-of-bounds access, use after free and undefined behaviour then stop the
# program with a report instead of passing unnoticed. scripts/sanitize.sh builds and runs the
# C++ and Python suites this way; the Python module needs libasan preloaded into the interpreter.
option(PI2KCCA_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
if(PI2KCCA_SANITIZE)
  # -O1, as ASan's documentation advises: the Debug build's -O0 Eigen made the sanitized tests
  # 100x slower than Release (a 10,000-iteration test took 348 s against 3 s). Eigen's
  # assertions stay on (no NDEBUG), and ASan and UBSan instrument the code before it is
  # optimised, so they check the same accesses and operations.
  add_compile_options(-fsanitize=address,undefined -fno-sanitize-recover=undefined
                      -fno-omit-frame-pointer -O1)
  add_link_options(-fsanitize=address,undefined)
  # Under ASan Eigen switches to its own offset allocator, but Debian's orocos KDL was built with
  # plain malloc/free and 16-byte alignment: blocks then cross the boundary and are freed wrongly
  # (bad-free in ChainIkSolverPos_LMA::CartToJnt). Keep KDL's choice; ASan's malloc is 16-byte
  # aligned on x86-64, which is all that Eigen needs at that alignment.
  add_compile_definitions(EIGEN_MALLOC_ALREADY_ALIGNED=1 EIGEN_MAX_ALIGN_BYTES=16)
  # target_clones (PI2KCCA_HOT_LOOP) stays on: GCC leaves the resolvers that pick a clone at load
  # time uninstrumented (they only read the CPU's features), so they are safe even when they run
  # before the ASan runtime has started, and the chosen clone is instrumented like any code.
endif()

# --- Dependencies (Debian packages) -------------------------------------------------------
find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(urdfdom REQUIRED)
find_package(nlohmann_json 3.10 REQUIRED)
find_package(tomlplusplus 3 REQUIRED)
# orocos_kdl's config only sets variables; wrap it in an imported target.
find_package(orocos_kdl REQUIRED)
if(NOT TARGET pi2kcca::orocos_kdl)
  find_library(PI2KCCA_KDL_LIBRARY NAMES ${orocos_kdl_LIBRARIES}
               HINTS ${orocos_kdl_LIBRARY_DIRS} REQUIRED)
  add_library(pi2kcca::orocos_kdl UNKNOWN IMPORTED)
  set_target_properties(pi2kcca::orocos_kdl PROPERTIES
    IMPORTED_LOCATION "${PI2KCCA_KDL_LIBRARY}"
    INTERFACE_INCLUDE_DIRECTORIES "${orocos_kdl_INCLUDE_DIRS}")
endif()

# --- The core library -----------------------------------------------------------------------
add_subdirectory(cpp)

if(PI2KCCA_BUILD_PYTHON)
  find_package(Python 3.9 REQUIRED COMPONENTS Interpreter Development.Module)
  # pybind11 >= 2.12 from PyPI: Debian's 2.10 gives wrong results with numpy 2.
  find_package(pybind11 2.12 CONFIG REQUIRED)
  add_subdirectory(bindings)
endif()

if(PI2KCCA_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests/cpp)
endif()

if(PI2KCCA_BUILD_BENCHMARKS)
  add_subdirectory(benchmarks)
endif()
