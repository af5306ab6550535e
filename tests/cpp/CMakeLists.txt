find_package(GTest REQUIRED)
find_package(Threads REQUIRED)
add_executable(pi2kcca_tests
  test_common.cpp
  test_cost.cpp
  test_task_space_cost.cpp
  test_dmp.cpp
  test_pi2.cpp
  test_cma.cpp
  test_acceptance.cpp
  test_robots.cpp
  test_tasks.cpp
  test_kcca.cpp
  test_outer_loop.cpp
  test_kinematics_threads.cpp
  test_credit.cpp
  test_warm_start.cpp
  test_refinement.cpp
  test_calibration.cpp
  # The demo's JSON text, which must be the Python package's (cpp/apps/json_text.hpp).
  test_json_text.cpp
  ${PROJECT_SOURCE_DIR}/cpp/apps/json_text.cpp
)
target_include_directories(pi2kcca_tests PRIVATE ${PROJECT_SOURCE_DIR}/cpp/apps)
target_link_libraries(pi2kcca_tests PRIVATE pi2kcca::core GTest::gtest_main Threads::Threads
                      nlohmann_json::nlohmann_json)
target_compile_definitions(pi2kcca_tests PRIVATE
  PI2KCCA_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
include(GoogleTest)
gtest_discover_tests(pi2kcca_tests DISCOVERY_TIMEOUT 60)

# The demo binary end to end on its default preset, briefly: the C++-only path from a task to
# the via-point errors. And a user mistake must fail (exit status 2), not crash.
if(TARGET pi2kcca_demo)
  # With --output DIR: the run folder of `pi2kcca run` (tests/python/test_determinism.py
  # compares its files with the Python package's).
  add_test(NAME pi2kcca_demo.default_task COMMAND pi2kcca_demo --iterations 3
           --output "${CMAKE_CURRENT_BINARY_DIR}/demo-run")
  set_tests_properties(pi2kcca_demo.default_task PROPERTIES
    PASS_REGULAR_EXPRESSION "iteration    0  J = [^\n]*\n  iteration    1  J = .*iteration    3  J = .*via point 2 at 3.6 s: Cartesian error.*wrote run.json, dmp.json, trajectory.csv, trajectory.json to [^\n]*demo-run/\n$")
  add_test(NAME pi2kcca_demo.every_algorithm COMMAND pi2kcca_demo sawyer-one-via
           --algorithm pi2 --iterations 2 --seed 7)
  set_tests_properties(pi2kcca_demo.every_algorithm PROPERTIES
    PASS_REGULAR_EXPRESSION "end point: Cartesian error")
  # A task-space preset: the cost runs forward kinematics in the loop, and success is reported.
  add_test(NAME pi2kcca_demo.task_space COMMAND pi2kcca_demo scara-two-via-task
           --algorithm pi2_cma --iterations 3)
  set_tests_properties(pi2kcca_demo.task_space PROPERTIES
    PASS_REGULAR_EXPRESSION "scara-two-via-task.*via point 2 at 3.6 s: Cartesian error.*success \\(via <= 1 mm, end <= 5 mm\\): never met; not met at the end")
  # An output folder that cannot be made: refused before the run, one line, exit status 2.
  add_test(NAME pi2kcca_demo.unwritable_output COMMAND pi2kcca_demo --output
           "${CMAKE_CURRENT_SOURCE_DIR}/CMakeLists.txt/run")
  set_tests_properties(pi2kcca_demo.unwritable_output PROPERTIES
    PASS_REGULAR_EXPRESSION "^pi2kcca_demo: cannot write to the output folder [^\n]*CMakeLists.txt/run: [^\n]*\n$")
  add_test(NAME pi2kcca_demo.unknown_task COMMAND pi2kcca_demo no-such-task)
  # (A pass expression makes CTest ignore the exit status; the message is the stricter check.)
  set_tests_properties(pi2kcca_demo.unknown_task PROPERTIES
    PASS_REGULAR_EXPRESSION "^pi2kcca_demo: unknown task 'no-such-task'[^\n]*\n$")
  # A gap preset (an actual robot beside the model): run from the task's warm start with every
  # roll-out on the robot drawn from --seed, the errors the robot's with the model's beside them
  # (tests/python/test_determinism.py compares the record with Python's, bit for bit, and the
  # errors with the robot's and the model's own).
  add_test(NAME pi2kcca_demo.gap_task COMMAND pi2kcca_demo sawyer-one-via-gap --iterations 2
           --seed 3)
  set_tests_properties(pi2kcca_demo.gap_task PROPERTIES
    PASS_REGULAR_EXPRESSION "\nfrom the model warm start: J on the model [^\n]*\nevery roll-out on the task's actual robot \\(its errors drawn from seed 3; .*\nvia point 1 at 1.2 s: Cartesian error [0-9.]+ mm on the robot \\([0-9.]+ mm on the model\\)\nend point: Cartesian error [0-9.]+ mm on the robot \\([0-9.]+ mm on the model\\)\nsuccess .*: never met; not met at the end\n")
  # --warm-start overrides the task file's: the kinematic start on a task without a gap (on
  # the model: no robot line, no model's prediction beside the errors).
  add_test(NAME pi2kcca_demo.warm_start COMMAND pi2kcca_demo scara-two-via-task
           --warm-start kinematic --iterations 1)
  set_tests_properties(pi2kcca_demo.warm_start PROPERTIES
    PASS_REGULAR_EXPRESSION "\nfrom the kinematic warm start: J on the model [^\n]*\n  iteration    0  J = .*\nvia point 2 at 3.6 s: Cartesian error [0-9.]+ mm\n")
  set_tests_properties(pi2kcca_demo.warm_start PROPERTIES FAIL_REGULAR_EXPRESSION "robot")
  add_test(NAME pi2kcca_demo.bad_warm_start COMMAND pi2kcca_demo --warm-start best)
  set_tests_properties(pi2kcca_demo.bad_warm_start PROPERTIES
    PASS_REGULAR_EXPRESSION "^pi2kcca_demo: --warm-start: expected demonstration, model or kinematic, got 'best'\n$")
endif()

# Every ```cpp block of README.md and docs/*.md, compiled and run as written (issue 16):
# tests/cpp/docs_examples.py writes them into one program, regenerated when a page changes.
find_package(Python3 REQUIRED COMPONENTS Interpreter)
file(GLOB docs_pages CONFIGURE_DEPENDS "${PROJECT_SOURCE_DIR}/docs/*.md")
list(PREPEND docs_pages "${PROJECT_SOURCE_DIR}/README.md")
add_custom_command(
  OUTPUT "${CMAKE_CURRENT_BINARY_DIR}/docs_examples.cpp"
  COMMAND Python3::Interpreter "${CMAKE_CURRENT_SOURCE_DIR}/docs_examples.py"
          "${CMAKE_CURRENT_BINARY_DIR}/docs_examples.cpp" ${docs_pages}
  DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/docs_examples.py" ${docs_pages}
  COMMENT "Extracting the C++ examples of the documentation")
add_executable(pi2kcca_docs_examples "${CMAKE_CURRENT_BINARY_DIR}/docs_examples.cpp")
target_link_libraries(pi2kcca_docs_examples PRIVATE pi2kcca::core)
add_test(NAME docs.cpp_examples COMMAND pi2kcca_docs_examples)
# One "ok" line per block, in page order: a block that is not run would be missing.
set_tests_properties(docs.cpp_examples PROPERTIES
  PASS_REGULAR_EXPRESSION "ok README.md:[0-9]+\nok robots.md:[0-9]+\n.*ok tasks.md:[0-9]+\n$")
