pybind11_add_module(_core MODULE
  module.cpp
  bind_common.cpp
  bind_dmp.cpp
  bind_robots.cpp
  bind_kcca.cpp
  bind_cost.cpp
  bind_pi2.cpp
  bind_tasks.cpp
  bind_warm_start.cpp
  bind_refinement.cpp
)
target_link_libraries(_core PRIVATE pi2kcca::core)
target_compile_definitions(_core PRIVATE PI2KCCA_VERSION_STRING="${PROJECT_VERSION}")
install(TARGETS _core LIBRARY DESTINATION pi2kcca)

# Type stubs (pi2kcca/_core.pyi, beside python/pi2kcca/py.typed) made from the built module by
# pybind11-stubgen, a build requirement in pyproject.toml. Off under the sanitizers, whose
# module cannot be imported without the ASan runtime preloaded.
if(DEFINED SKBUILD AND NOT PI2KCCA_SANITIZE)
  set(PI2KCCA_STUBS_DEFAULT ON)
else()
  set(PI2KCCA_STUBS_DEFAULT OFF)
endif()
option(PI2KCCA_STUBS "Generate the Python module's type stubs (needs pybind11-stubgen, numpy)"
       ${PI2KCCA_STUBS_DEFAULT})
if(PI2KCCA_STUBS)
  set(stubs_dir ${CMAKE_CURRENT_BINARY_DIR}/stubs)
  add_custom_command(
    OUTPUT ${stubs_dir}/pi2kcca/_core.pyi
    COMMAND ${Python_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/make_stubs.py
            $<TARGET_FILE:_core> ${stubs_dir}
    DEPENDS _core ${CMAKE_CURRENT_SOURCE_DIR}/make_stubs.py
    COMMENT "Type stubs of pi2kcca._core (pybind11-stubgen)"
    VERBATIM)
  add_custom_target(_core_stubs ALL DEPENDS ${stubs_dir}/pi2kcca/_core.pyi)
  install(FILES ${stubs_dir}/pi2kcca/_core.pyi DESTINATION pi2kcca)
endif()
