# PCPA front end (docs/pcpa.md): bearing estimators, locate and calibration builder
# (src/pcpa.c, in psdrx_core) and their test, which also runs the `psdrx bearing` /
# `psdrx locate` / `psdrx pcpa-calibrate` subcommands (cli/cmd_pcpa.c, linked into psdrx by
# CMakeLists.txt). Include from sw_arm/CMakeLists.txt after the psdrx_core and psdrx targets
# are defined:
#   include(cmake/pcpa.cmake)
# The golden vectors are generated at test time by the numpy reference (ctest fixture
# pcpa_vectors: python -m psdrx.pcpa.vectors <build>/pcpa_golden), so `ctest` needs the
# project's Python (PSDRX_PYTHON, default: the repository's .venv).
set(PSDRX_PCPA_DIR ${CMAKE_CURRENT_LIST_DIR}/..)

target_sources(psdrx_core PRIVATE ${PSDRX_PCPA_DIR}/src/pcpa.c)

if(PSDRX_TESTS)
  # idempotent (cached) and independent of where this file is included
  enable_testing()
  find_library(CMOCKA_LIB cmocka REQUIRED)
  find_path(CMOCKA_INCLUDE cmocka.h REQUIRED)
  add_executable(test_pcpa ${PSDRX_PCPA_DIR}/tests/test_pcpa.c ${PSDRX_PCPA_DIR}/cli/cmd_pcpa.c
                 ${PSDRX_PCPA_DIR}/cli/cli_args.c ${PSDRX_PCPA_DIR}/cli/cli_io.c)
  target_include_directories(test_pcpa PRIVATE ${CMOCKA_INCLUDE} ${PSDRX_PCPA_DIR}/cli)
  target_link_libraries(test_pcpa PRIVATE psdrx_core ${CMOCKA_LIB})
  if(EXISTS ${PSDRX_PCPA_DIR}/../.venv/bin/python)
    set(_pcpa_py ${PSDRX_PCPA_DIR}/../.venv/bin/python)
  else()
    find_program(_pcpa_py python3)
  endif()
  set(PSDRX_PYTHON ${_pcpa_py} CACHE FILEPATH "Python with numpy for the PCPA golden vectors")
  set(PSDRX_SIM_DIR ${PSDRX_PCPA_DIR}/../sim CACHE PATH "the Python model (sim/) for the PCPA golden vectors")
  set(PSDRX_PCPA_VECTORS ${CMAKE_BINARY_DIR}/pcpa_golden)
  add_test(NAME pcpa_vectors
           COMMAND ${CMAKE_COMMAND} -E env PYTHONPATH=${PSDRX_SIM_DIR}
                   ${PSDRX_PYTHON} -m psdrx.pcpa.vectors ${PSDRX_PCPA_VECTORS})
  set_tests_properties(pcpa_vectors PROPERTIES FIXTURES_SETUP pcpa_vectors)
  add_test(NAME pcpa COMMAND test_pcpa ${PSDRX_PCPA_VECTORS})
  set_tests_properties(pcpa PROPERTIES FIXTURES_REQUIRED pcpa_vectors)
endif()
