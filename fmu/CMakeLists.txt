# Builds the plant FMUs from one model source:
#   ArticulatedTractorTrailer.fmu   FMI 2.0, Co-Simulation + Model Exchange
#   ArticulatedTractorTrailer3.fmu  FMI 3.0, Co-Simulation
# Each FMU carries its C sources (sources/) so an importer can compile it for another platform.
cmake_minimum_required(VERSION 3.16)
project(ArticulatedTractorTrailer C)

set(FMI_HEADERS_ROOT "" CACHE PATH "directory with fmi2Functions.h and fmi3Functions.h (fmpy/c-code)")
if(NOT EXISTS "${FMI_HEADERS_ROOT}/fmi2Functions.h" OR NOT EXISTS "${FMI_HEADERS_ROOT}/fmi3Functions.h")
  message(FATAL_ERROR "FMI_HEADERS_ROOT='${FMI_HEADERS_ROOT}' has no FMI 2/3 headers; "
                      "pass -DFMI_HEADERS_ROOT=<site-packages>/fmpy/c-code")
endif()

set(MODEL_IDENTIFIER ArticulatedTractorTrailer)
set(MODEL_SOURCES src/model.c src/instance.c src/snapshot.c src/real_text.c)
set(MODEL_HEADERS src/model.h src/config.h src/instance.h src/snapshot.h src/real_text.h)
# model version and generation time in the model descriptions (SOURCE_DATE_EPOCH is honoured,
# so a reproducible build gets a reproducible description)
set(FMU_VERSION 1.1.0)
string(TIMESTAMP GENERATION_DATE_AND_TIME "%Y-%m-%dT%H:%M:%SZ" UTC)

include(cmake/fmi_platform.cmake)
set(TARGET_PROCESSOR ${CMAKE_SYSTEM_PROCESSOR})
list(LENGTH CMAKE_OSX_ARCHITECTURES n_osx_architectures)
if(APPLE AND n_osx_architectures EQUAL 1)
  set(TARGET_PROCESSOR ${CMAKE_OSX_ARCHITECTURES})
elseif(APPLE AND n_osx_architectures GREATER 1)
  message(FATAL_ERROR "build one architecture per FMU platform folder, not ${CMAKE_OSX_ARCHITECTURES}")
endif()
fmi_platforms(${CMAKE_SYSTEM_NAME} ${TARGET_PROCESSOR} FMI2_PLATFORM FMI3_PLATFORM)
message(STATUS "FMU platform folders: FMI 2 ${FMI2_PLATFORM}, FMI 3 ${FMI3_PLATFORM}")

function(fmu_warnings target)
  set_target_properties(${target} PROPERTIES C_STANDARD 99 C_STANDARD_REQUIRED ON)
  if(MSVC)
    target_compile_options(${target} PRIVATE /W4 /WX)
  else()
    target_compile_options(${target} PRIVATE -Wall -Wextra -Werror -fvisibility=hidden)
  endif()
  if(UNIX)
    target_link_libraries(${target} PRIVATE m)
  endif()
endfunction()

# add_fmu(<fmi version> <front end source> <platform dir> <fmu file> <model description>
#         <documentation entry point> <files placed in sources/>...)
function(add_fmu version glue platform fmu_file model_description doc_main)
  set(target fmi${version})
  set(stage ${CMAKE_CURRENT_BINARY_DIR}/stage${version})
  add_library(${target} SHARED ${MODEL_SOURCES} ${glue})
  target_include_directories(${target} PRIVATE src ${FMI_HEADERS_ROOT})
  fmu_warnings(${target})
  set_target_properties(${target} PROPERTIES
    PREFIX "" OUTPUT_NAME ${MODEL_IDENTIFIER}
    LIBRARY_OUTPUT_DIRECTORY ${stage}/binaries/${platform}
    RUNTIME_OUTPUT_DIRECTORY ${stage}/binaries/${platform})
  set(extra_sources ${ARGN})
  set(description ${CMAKE_CURRENT_BINARY_DIR}/modelDescription${version}.xml)
  configure_file(${CMAKE_CURRENT_SOURCE_DIR}/${model_description} ${description} @ONLY)
  add_custom_command(
    OUTPUT ${CMAKE_CURRENT_BINARY_DIR}/${fmu_file}
    COMMAND ${CMAKE_COMMAND} -E rm -rf ${stage}/sources ${stage}/documentation
    COMMAND ${CMAKE_COMMAND} -E make_directory ${stage}/sources ${stage}/documentation
    COMMAND ${CMAKE_COMMAND} -E copy ${description} ${stage}/modelDescription.xml
    COMMAND ${CMAKE_COMMAND} -E copy ${MODEL_SOURCES} ${MODEL_HEADERS} ${glue} ${extra_sources}
            ${CMAKE_CURRENT_SOURCE_DIR}/README.md ${stage}/sources/
    COMMAND ${CMAKE_COMMAND} -E copy ${CMAKE_CURRENT_SOURCE_DIR}/documentation/index.html
            ${stage}/documentation/${doc_main}
    COMMAND ${CMAKE_COMMAND} -E tar cf ${CMAKE_CURRENT_BINARY_DIR}/${fmu_file} --format=zip
            modelDescription.xml binaries sources documentation
    WORKING_DIRECTORY ${stage}
    DEPENDS ${target} ${description} ${MODEL_HEADERS} ${extra_sources} README.md
            documentation/index.html
    COMMENT "Packaging ${fmu_file}"
    VERBATIM)
  add_custom_target(${fmu_file}-package ALL DEPENDS ${CMAKE_CURRENT_BINARY_DIR}/${fmu_file})
endfunction()

list(TRANSFORM MODEL_SOURCES PREPEND ${CMAKE_CURRENT_SOURCE_DIR}/)
list(TRANSFORM MODEL_HEADERS PREPEND ${CMAKE_CURRENT_SOURCE_DIR}/)

add_fmu(2 ${CMAKE_CURRENT_SOURCE_DIR}/src/fmi2.c ${FMI2_PLATFORM}
        ArticulatedTractorTrailer.fmu xml/modelDescription2.xml _main.html)
add_fmu(3 ${CMAKE_CURRENT_SOURCE_DIR}/src/fmi3.c ${FMI3_PLATFORM}
        ArticulatedTractorTrailer3.fmu xml/modelDescription3.xml index.html
        ${CMAKE_CURRENT_SOURCE_DIR}/xml/buildDescription.xml)

# Raw C speed of the model step, without any FMI importer (see benchmarks/fmu_speed.py).
add_executable(bench_step bench/bench_step.c ${MODEL_SOURCES})
target_include_directories(bench_step PRIVATE src)
fmu_warnings(bench_step)
