# psdrx ARM Linux application: core library (math, config, records), register access layer
# with backends, the `psdrx` CLI and its cmocka tests.
#   host:  cmake -S sw_arm -B build/host [-DPSDRX_SANITIZE=ON]
#   arm:   cmake -S sw_arm -B build/arm -DCMAKE_TOOLCHAIN_FILE=sw_arm/cmake/arm-linux-gnueabihf.cmake
#          [-DPSDRX_STATIC=ON]
cmake_minimum_required(VERSION 3.18)
project(psdrx VERSION 0.1.0 LANGUAGES C)

option(PSDRX_SANITIZE "build with AddressSanitizer + UndefinedBehaviorSanitizer" OFF)
option(PSDRX_STATIC "link the psdrx binary statically" OFF)
option(PSDRX_TESTS "build the cmocka unit tests" ON)
option(PSDRX_FUZZ "build the libFuzzer target (clang only)" OFF)
option(PSDRX_MQTT "psdrx run --mqtt (libmosquitto; dynamic link: Debian ships no static archive)" ON)

set(CMAKE_C_STANDARD 11)
set(CMAKE_C_STANDARD_REQUIRED ON)
set(CMAKE_C_EXTENSIONS OFF)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE RelWithDebInfo)
endif()
set(CMAKE_C_FLAGS_RELWITHDEBINFO "-O2 -g")
# _FILE_OFFSET_BITS=64: 64-bit readdir/off_t on the 32-bit ARM build (readdir of 64-bit hashed
# directory offsets fails with EOVERFLOW otherwise, seen under qemu-arm on the host fs)
add_compile_definitions(_GNU_SOURCE _FILE_OFFSET_BITS=64 PSDRX_VERSION_STRING="${PROJECT_VERSION}")
add_compile_options(-Wall -Wextra -Wshadow -Wstrict-prototypes -Wmissing-prototypes
                    -Wno-missing-field-initializers -Werror=implicit-function-declaration)
if(PSDRX_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-sanitize-recover=all
                      -fno-omit-frame-pointer)
  add_link_options(-fsanitize=address,undefined)
endif()

find_path(LAPACKE_INCLUDE lapacke.h REQUIRED)
if(PSDRX_STATIC)
  find_library(LAPACKE_LIB liblapacke.a REQUIRED)
  # reference LAPACK/BLAS (single-threaded) rather than the OpenBLAS alternative
  find_library(LAPACK_LIB liblapack.a PATH_SUFFIXES lapack REQUIRED)
  find_library(BLAS_LIB libblas.a PATH_SUFFIXES blas REQUIRED)
  # static reference LAPACK needs the Fortran runtime (gcc's libgfortran.a)
  execute_process(COMMAND ${CMAKE_C_COMPILER} -print-file-name=libgfortran.a
                  OUTPUT_VARIABLE GFORTRAN_A OUTPUT_STRIP_TRAILING_WHITESPACE)
  if(NOT EXISTS "${GFORTRAN_A}")
    message(FATAL_ERROR "PSDRX_STATIC: libgfortran.a not found for ${CMAKE_C_COMPILER} "
                        "(install libgfortran-12-dev or libgfortran-12-dev-armhf-cross)")
  endif()
  set(LINALG_LIBS ${LAPACKE_LIB} ${LAPACK_LIB} ${BLAS_LIB} ${GFORTRAN_A})
else()
  find_library(LAPACKE_LIB lapacke REQUIRED)
  set(LINALG_LIBS ${LAPACKE_LIB})
endif()

# yyjson 0.10.0 (MIT), built from source into the binary (no runtime dependency on the board):
# fetched by scripts/setup.sh (cargo vendor, pinned version + sha256) into build/third_party/yyjson
set(PSDRX_YYJSON_DIR "${CMAKE_CURRENT_SOURCE_DIR}/../build/third_party/yyjson" CACHE PATH
    "yyjson source tree (scripts/setup.sh fetches it)")
if(NOT EXISTS "${PSDRX_YYJSON_DIR}/src/yyjson.c")
  message(FATAL_ERROR "yyjson not found in ${PSDRX_YYJSON_DIR}: run scripts/setup.sh (make setup)")
endif()
add_library(yyjson STATIC ${PSDRX_YYJSON_DIR}/src/yyjson.c)
target_include_directories(yyjson SYSTEM PUBLIC ${PSDRX_YYJSON_DIR}/src)
# JSON Pointer/Patch/merge utilities are not used; third-party code: no project warnings
target_compile_definitions(yyjson PUBLIC YYJSON_DISABLE_UTILS=1)
target_compile_options(yyjson PRIVATE -w -O2)
if(PSDRX_SANITIZE)
  # ASan on yyjson too (memory errors at its boundary with our code), but not UBSan: UBSan
  # makes this 10k-line file take minutes to compile; our own code keeps ASan + UBSan
  target_compile_options(yyjson PRIVATE -O1 -g0 -fno-sanitize=undefined)
endif()

add_library(psdrx_core STATIC src/core.c src/calib.c src/intrinsics.c src/config.c src/json.c
            src/lines.c src/motion.c src/numconv.c src/records.c src/regio.c src/run.c)
target_include_directories(psdrx_core PUBLIC include ${LAPACKE_INCLUDE})
target_link_libraries(psdrx_core PUBLIC yyjson ${LINALG_LIBS} m)

# the command line (cli/): dispatcher, option framework and file helpers, one cmd_*.c per
# group of subcommands
set(PSDRX_CLI_COMMON cli/cli_args.c cli/cli_io.c)
add_executable(psdrx cli/main.c ${PSDRX_CLI_COMMON} cli/cmd_solve.c cli/cmd_calibrate.c
               cli/cmd_run.c cli/cmd_pcpa.c src/mqtt_out.c)
target_link_libraries(psdrx PRIVATE psdrx_core)
# MQTT output (docs/site.md): libmosquitto has no static archive in Debian 12, so a static
# build (PSDRX_STATIC, the ARM default) has no MQTT unless a libmosquitto.a is found
if(PSDRX_MQTT)
  if(PSDRX_STATIC)
    find_library(MOSQUITTO_LIB libmosquitto.a)
  else()
    find_library(MOSQUITTO_LIB mosquitto)
  endif()
  find_path(MOSQUITTO_INCLUDE mosquitto.h)
  if(MOSQUITTO_LIB AND MOSQUITTO_INCLUDE)
    find_package(Threads REQUIRED)
    target_compile_definitions(psdrx PRIVATE PSDRX_HAVE_MQTT=1)
    target_include_directories(psdrx PRIVATE ${MOSQUITTO_INCLUDE})
    target_link_libraries(psdrx PRIVATE ${MOSQUITTO_LIB} Threads::Threads)
  else()
    message(STATUS "psdrx: no libmosquitto for this link mode: built without MQTT "
                   "(static: none in Debian; build with PSDRX_STATIC=OFF)")
  endif()
endif()
if(PSDRX_STATIC)
  target_link_options(psdrx PRIVATE -static)
endif()
install(TARGETS psdrx RUNTIME DESTINATION bin)

# PCPA front end (seed 000): bearing estimators, locate, calibration builder, their test
include(cmake/pcpa.cmake)

add_executable(bench_solve bench/bench_solve.c)
target_link_libraries(bench_solve PRIVATE psdrx_core)

if(PSDRX_FUZZ)
  # one libFuzzer binary per input surface (mk/sw.mk runs each)
  find_package(Threads REQUIRED)
  foreach(f fuzz_records fuzz_sock fuzz_replay fuzz_calib fuzz_lines)
    add_executable(${f} fuzz/${f}.c)
    target_compile_options(${f} PRIVATE -fsanitize=fuzzer,address,undefined)
    target_link_options(${f} PRIVATE -fsanitize=fuzzer,address,undefined)
    target_link_libraries(${f} PRIVATE psdrx_core Threads::Threads)
  endforeach()
  target_compile_options(psdrx_core PRIVATE -fsanitize=fuzzer-no-link,address,undefined)
  # coverage + ASan inside yyjson so the fuzzer explores its parser (UBSan only on our code,
  # see above)
  target_compile_options(yyjson PRIVATE -O1 -g0 -fsanitize=fuzzer-no-link,address)
endif()

if(PSDRX_TESTS)
  enable_testing()
  find_library(CMOCKA_LIB cmocka REQUIRED)
  find_path(CMOCKA_INCLUDE cmocka.h REQUIRED)
  foreach(t test_core test_calib test_intrinsics test_config test_records test_numconv test_golden)
    add_executable(${t} tests/${t}.c)
    target_include_directories(${t} PRIVATE ${CMOCKA_INCLUDE})
    target_link_libraries(${t} PRIVATE psdrx_core ${CMOCKA_LIB})
  endforeach()
  find_package(Threads REQUIRED)
  add_executable(test_regio tests/test_regio.c tests/sock_server.c)
  target_include_directories(test_regio PRIVATE ${CMOCKA_INCLUDE})
  target_link_libraries(test_regio PRIVATE psdrx_core ${CMOCKA_LIB} Threads::Threads)
  add_test(NAME regio COMMAND test_regio)
  add_executable(test_run tests/test_run.c tests/sock_server.c)
  target_include_directories(test_run PRIVATE ${CMOCKA_INCLUDE})
  target_link_libraries(test_run PRIVATE psdrx_core ${CMOCKA_LIB} Threads::Threads)
  add_test(NAME run COMMAND test_run)
  add_executable(fake_pl tests/fake_pl.c tests/sock_server.c)
  target_include_directories(fake_pl PRIVATE include)
  target_link_libraries(fake_pl PRIVATE Threads::Threads m)
  add_test(NAME core COMMAND test_core)
  add_test(NAME calib COMMAND test_calib)
  add_test(NAME intrinsics COMMAND test_intrinsics)
  add_test(NAME config COMMAND test_config)
  add_test(NAME records COMMAND test_records)
  add_test(NAME numconv COMMAND test_numconv)
  # golden vectors from the numpy reference (python -m psdrx.golden); directory given
  # at configure time, written into build/ by make
  set(PSDRX_GOLDEN_DIR "" CACHE PATH "directory of golden vectors from python -m psdrx.golden")
  if(PSDRX_GOLDEN_DIR)
    add_test(NAME golden COMMAND test_golden ${PSDRX_GOLDEN_DIR})
  endif()
endif()
