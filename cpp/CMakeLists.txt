# The core library: static with position-independent code, so that the Python module, the
# gtest executable and the demo binary all link the same objects.
add_library(pi2kcca_core STATIC
  src/cma/covariance_update.cpp
  src/common/checks.cpp
  src/common/files.cpp
  src/common/sha256.cpp
  src/common/time_grid.cpp
  src/dmp/demonstration.cpp
  src/dmp/dmp.cpp
  src/dmp/dmp_io.cpp
  src/kcca/kcca.cpp
  src/kcca/kernels.cpp
  src/kcca/outer_loop.cpp
  src/kcca/prediction.cpp
  src/cost/cost.cpp
  src/cost/task_space_cost.cpp
  src/cost/via_point_cost.cpp
  src/pi2/optimizer.cpp
  src/pi2/pi2_update.cpp
  src/robots/builtin_robots.cpp
  src/robots/calibration.cpp
  src/robots/kinematic_chain.cpp
  src/robots/kinematics_solver.cpp
  src/robots/robot_model.cpp
  src/robots/urdf_to_kdl.cpp
  src/tasks/actual_robot.cpp
  src/tasks/presets.cpp
  src/tasks/refinement.cpp
  src/tasks/success.cpp
  src/tasks/task.cpp
  src/tasks/task_config.cpp
  src/tasks/task_report.cpp
  src/tasks/warm_start.cpp
)
add_library(pi2kcca::core ALIAS pi2kcca_core)
set_target_properties(pi2kcca_core PROPERTIES POSITION_INDEPENDENT_CODE ON)
target_include_directories(pi2kcca_core PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<BUILD_INTERFACE:${CMAKE_CURRENT_BINARY_DIR}/include>)
target_link_libraries(pi2kcca_core PUBLIC
  Eigen3::Eigen urdfdom::urdfdom_model pi2kcca::orocos_kdl
  PRIVATE nlohmann_json::nlohmann_json tomlplusplus::tomlplusplus)
# Eigen's run-time allocation guard is compiled in everywhere (one definition for every
# translation unit), so that tests can prove the hot paths allocate nothing.
target_compile_definitions(pi2kcca_core PUBLIC EIGEN_RUNTIME_NO_MALLOC)
target_compile_options(pi2kcca_core PRIVATE
  $<$<CXX_COMPILER_ID:GNU,Clang>:-Wall -Wextra -Wpedantic>
  # Nothing here relies on floating-point traps. Without them GCC may evaluate both sides of a
  # select, which the vectorised loops of PI2KCCA_HOT_LOOP need (exp_nonpositive, the softmax);
  # the values computed are the same.
  $<$<CXX_COMPILER_ID:GNU>:-fno-trapping-math>
  # simd::Vec4 never crosses a call (its helpers are always inlined), so GCC's note that passing
  # one by value has another calling convention with AVX than without does not apply.
  $<$<CXX_COMPILER_ID:GNU>:-Wno-psabi>)

configure_file(include/pi2kcca/version.hpp.in include/pi2kcca/version.hpp @ONLY)
include(cmake/embed_text_files.cmake)
pi2kcca_embed_text_files(
  HEADER "${CMAKE_CURRENT_BINARY_DIR}/include/pi2kcca/robots/builtin_urdfs.hpp"
  STRUCT BuiltinUrdf ARRAY kBuiltinUrdfs EXTENSION .urdf
  DIR "${PROJECT_SOURCE_DIR}/python/pi2kcca/data/robots" NAMES scara sawyer)
pi2kcca_embed_text_files(
  HEADER "${CMAKE_CURRENT_BINARY_DIR}/include/pi2kcca/tasks/builtin_presets.hpp"
  STRUCT BuiltinPreset ARRAY kBuiltinPresets EXTENSION .toml
  DIR "${PROJECT_SOURCE_DIR}/python/pi2kcca/data/tasks"
  NAMES scara-one-via scara-two-via sawyer-one-via scara-one-via-task scara-two-via-task
        sawyer-one-via-task scara-two-via-gap sawyer-one-via-gap)

if(PI2KCCA_BUILD_APPS)
  # The demo and the writer of its run folder (the format of the Python package's `pi2kcca run`).
  add_executable(pi2kcca_demo apps/pi2kcca_demo.cpp apps/run_folder.cpp apps/json_text.cpp)
  target_link_libraries(pi2kcca_demo PRIVATE pi2kcca::core nlohmann_json::nlohmann_json)
  target_compile_options(pi2kcca_demo PRIVATE $<$<CXX_COMPILER_ID:GNU,Clang>:-Wall -Wextra -Wpedantic>)
  if(DEFINED SKBUILD)
    # Into the environment's bin/ beside the `pi2kcca` command.
    install(TARGETS pi2kcca_demo RUNTIME DESTINATION "${SKBUILD_SCRIPTS_DIR}")
  endif()
endif()
