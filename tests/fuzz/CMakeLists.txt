# The parsers' libFuzzer targets (`make fuzz`), a project of its own so that only
# the parsers are built with clang (libFuzzer needs it), under ASan + UBSan:
#   cmake -S tests/fuzz -B build/fuzz -DCMAKE_CXX_COMPILER=clang++ && cmake --build build/fuzz
# Each target is one fuzz_*.cpp beside this file plus the library sources it
# parses with; a new parser adds one caustic_fuzzer() line.
cmake_minimum_required(VERSION 3.25)
project(caustic_fuzz LANGUAGES CXX)

if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
  message(FATAL_ERROR "the fuzz targets need clang (libFuzzer): -DCMAKE_CXX_COMPILER=clang++")
endif()
set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
get_filename_component(ROOT ${CMAKE_CURRENT_SOURCE_DIR}/../.. ABSOLUTE)

add_compile_options(-O1 -g -fsanitize=fuzzer,address,undefined -fno-sanitize-recover=undefined)
add_link_options(-fsanitize=fuzzer,address,undefined)
include_directories(${ROOT}/core/include ${ROOT}/planner/include ${ROOT}/postproc/include
                    ${ROOT}/postproc/src ${ROOT}/machine/include ${ROOT}/apps ${ROOT}/pipeline/include)

find_package(fmt REQUIRED CONFIG)

# How every reader opens the user's file (core/io/user_files.h) and spells numbers (core/util/format.h).
add_library(fuzz_core_basics STATIC ${ROOT}/core/src/io/user_files.cpp ${ROOT}/core/src/util/format.cpp)
target_link_libraries(fuzz_core_basics PUBLIC fmt::fmt)

# The program parsers (RML-1, G-code) and what they read the machine with.
add_library(fuzz_program_parsers STATIC
  ${ROOT}/postproc/src/program.cpp ${ROOT}/postproc/src/program_reader.cpp
  ${ROOT}/postproc/src/rml1_reader.cpp ${ROOT}/postproc/src/gcode_reader.cpp
  ${ROOT}/postproc/src/dialect.cpp ${ROOT}/planner/src/machine.cpp)
target_link_libraries(fuzz_program_parsers PUBLIC fuzz_core_basics)

# caustic_fuzzer(NAME LIBRARIES...): fuzz_NAME.cpp linked with LIBRARIES.
function(caustic_fuzzer name)
  add_executable(fuzz_${name} ${CMAKE_CURRENT_SOURCE_DIR}/fuzz_${name}.cpp)
  target_link_libraries(fuzz_${name} PRIVATE ${ARGN})
endfunction()

caustic_fuzzer(rml1_parser fuzz_program_parsers)
caustic_fuzzer(gcode_parser fuzz_program_parsers)

# What `send --resume` reads: the program and job journals' parsers (machine/journal.h)
# and the job sidecar's (postproc/job_io.h), one target (each costs FUZZ_SECONDS in CI).
add_library(fuzz_journal_parser STATIC ${ROOT}/machine/src/journal.cpp ${ROOT}/postproc/src/job_io.cpp
  ${ROOT}/core/src/io/atomic_file.cpp ${ROOT}/core/src/io/json_file.cpp ${ROOT}/core/src/io/signal_cleanup.cpp
  ${ROOT}/planner/src/machine.cpp)
target_link_libraries(fuzz_journal_parser PUBLIC fuzz_core_basics)
caustic_fuzzer(journal fuzz_journal_parser)

# The TOML config readers (job, material, machine, tool, stock; pipeline/config)
# with the option checks they end in.
find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(tomlplusplus REQUIRED CONFIG)
file(GLOB FUZZ_CONFIG_SOURCES ${ROOT}/pipeline/src/config/*.cpp)
add_library(fuzz_config_readers STATIC ${FUZZ_CONFIG_SOURCES}
  ${ROOT}/core/src/lens/lens_options.cpp ${ROOT}/core/src/simulation/trace_options.cpp
  ${ROOT}/core/src/decomposition/decompose_options.cpp
  ${ROOT}/planner/src/machine.cpp ${ROOT}/planner/src/cutter.cpp ${ROOT}/planner/src/stock.cpp)
target_compile_definitions(fuzz_config_readers PUBLIC EIGEN_MPL2_ONLY)
target_link_libraries(fuzz_config_readers PUBLIC fuzz_core_basics Eigen3::Eigen tomlplusplus::tomlplusplus)
caustic_fuzzer(config_files fuzz_config_readers)
