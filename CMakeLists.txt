cmake_minimum_required(VERSION 3.22)
project(egohumanoid VERSION 0.1.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release)
endif()
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)

find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(orocos_kdl REQUIRED)
find_package(urdfdom REQUIRED)
find_package(PkgConfig REQUIRED)
pkg_check_modules(LCM REQUIRED IMPORTED_TARGET lcm)
find_package(Threads REQUIRED)
find_package(yaml-cpp REQUIRED)
find_program(LCM_GEN lcm-gen REQUIRED)

# --- ruckig (fetched as source by scripts/setup.sh through the package index) ---------------
set(RUCKIG_DIR ${CMAKE_CURRENT_SOURCE_DIR}/third_party/ruckig)
if(NOT EXISTS ${RUCKIG_DIR}/CMakeLists.txt)
  message(FATAL_ERROR "ruckig source missing in third_party/ruckig: run scripts/setup.sh (make build)")
endif()
set(BUILD_CLOUD_CLIENT OFF CACHE BOOL "" FORCE)
set(BUILD_PYTHON_MODULE OFF CACHE BOOL "" FORCE)
set(BUILD_TESTS OFF CACHE BOOL "" FORCE)
set(BUILD_EXAMPLES OFF CACHE BOOL "" FORCE)
set(BUILD_SHARED_LIBS OFF CACHE BOOL "" FORCE)
add_subdirectory(${RUCKIG_DIR} ${CMAKE_BINARY_DIR}/ruckig EXCLUDE_FROM_ALL SYSTEM)

# --- LCM types, generated at build time for C++ and Python (never committed) ------------------
file(GLOB LCM_TYPES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/lcm_types/*.lcm)
set(LCM_CPP_OUT ${CMAKE_BINARY_DIR}/lcmgen/cpp)
set(LCM_PY_OUT ${CMAKE_CURRENT_SOURCE_DIR}/python)   # python/egolcm/ (git-ignored)
set(LCM_STAMP ${CMAKE_BINARY_DIR}/lcmgen/stamp)
add_custom_command(
  OUTPUT ${LCM_STAMP}
  COMMAND ${CMAKE_COMMAND} -E make_directory ${LCM_CPP_OUT}
  COMMAND ${LCM_GEN} --cpp --cpp-hpath ${LCM_CPP_OUT} --python --ppath ${LCM_PY_OUT} ${LCM_TYPES}
  COMMAND ${CMAKE_COMMAND} -E touch ${LCM_STAMP}
  DEPENDS ${LCM_TYPES}
  COMMENT "lcm-gen: C++ and Python message types")
add_custom_target(lcm_types ALL DEPENDS ${LCM_STAMP})
add_library(egolcm_types INTERFACE)
target_include_directories(egolcm_types INTERFACE ${LCM_CPP_OUT})
# LCM 1.3.1's generated coders decode doubles through int64 pointer casts: with GCC's default strict
# aliasing at -O2 some fields decode as zeros. Every user of the generated headers needs this flag.
target_compile_options(egolcm_types INTERFACE -fno-strict-aliasing)
add_dependencies(egolcm_types lcm_types)

# --- default channel names and LCM URL from config/channels.yaml (generated, never committed) ---
add_executable(ego_gen_channels ${CMAKE_CURRENT_SOURCE_DIR}/cpp/tools/gen_channels.cpp)
target_link_libraries(ego_gen_channels PRIVATE yaml-cpp ego_warnings)
set(EGO_GEN_OUT ${CMAKE_BINARY_DIR}/generated)
add_custom_command(
  OUTPUT ${EGO_GEN_OUT}/egohumanoid/channels_generated.hpp
  COMMAND ${CMAKE_COMMAND} -E make_directory ${EGO_GEN_OUT}/egohumanoid
  COMMAND ego_gen_channels ${CMAKE_CURRENT_SOURCE_DIR}/config/channels.yaml ${EGO_GEN_OUT}/egohumanoid/channels_generated.hpp
  DEPENDS ego_gen_channels ${CMAKE_CURRENT_SOURCE_DIR}/config/channels.yaml
  COMMENT "channels_generated.hpp from config/channels.yaml")
add_custom_target(ego_channels_header DEPENDS ${EGO_GEN_OUT}/egohumanoid/channels_generated.hpp)

# --- warnings for our code only -----------------------------------------------------------------
add_library(ego_warnings INTERFACE)
target_compile_options(ego_warnings INTERFACE -Wall -Wextra -Wpedantic)

# --- core library: every cpp/src/<area>/*.cpp -------------------------------------------------
# Public headers (what the C ABI and other users build on) are in cpp/include/egohumanoid/; the
# internal ones sit beside their sources in cpp/src/<area>/, included as "<area>/x.hpp" by the core,
# the apps and the tests (cpp/apps/cli_args.hpp: the apps' own).
file(GLOB_RECURSE EGO_CORE_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/cpp/src/*.cpp)
list(FILTER EGO_CORE_SOURCES EXCLUDE REGEX "/cpp/src/dds_bridge/")   # its own library below (needs DDS)
add_library(egohumanoid_core STATIC ${EGO_CORE_SOURCES})
# The view splat mirrors numpy's float32 passes bit for bit: no fused multiply-adds (see the file).
set_source_files_properties(${CMAKE_CURRENT_SOURCE_DIR}/cpp/src/view/splat.cpp PROPERTIES COMPILE_OPTIONS -ffp-contract=off)
target_include_directories(egohumanoid_core PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/cpp/include ${EGO_GEN_OUT}
                                            PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/cpp/src)
target_link_libraries(egohumanoid_core
  PUBLIC Eigen3::Eigen ${orocos_kdl_LIBRARIES} ${urdfdom_LIBRARIES} ruckig::ruckig egolcm_types
         PkgConfig::LCM Threads::Threads yaml-cpp
  PRIVATE ego_warnings)
add_dependencies(egohumanoid_core ego_channels_header)
target_include_directories(egohumanoid_core SYSTEM PUBLIC ${orocos_kdl_INCLUDE_DIRS} ${urdfdom_INCLUDE_DIRS})
target_compile_definitions(egohumanoid_core PUBLIC
  EGO_SOURCE_DIR="${CMAKE_CURRENT_SOURCE_DIR}")

# --- C ABI shared library for Python (ctypes): every cpp/capi/*.cpp --------------------------
file(GLOB EGO_CAPI_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/cpp/capi/*.cpp)
if(EGO_CAPI_SOURCES)
  add_library(egohumanoid_c SHARED ${EGO_CAPI_SOURCES})
  target_link_libraries(egohumanoid_c PRIVATE egohumanoid_core ego_warnings)
  target_include_directories(egohumanoid_c PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/cpp/capi
                                          # the controller handle wraps the loop's internal headers, as the apps do
                                          PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/cpp/src)
  set_target_properties(egohumanoid_c PROPERTIES
    LIBRARY_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/lib CXX_VISIBILITY_PRESET hidden)
endif()

# --- executables: every cpp/apps/*.cpp is one program -----------------------------------------
file(GLOB EGO_APPS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/cpp/apps/*.cpp)
list(FILTER EGO_APPS EXCLUDE REGEX "/ego_dds_[a-z_]*\\.cpp$")         # DDS programs: see the DDS block
foreach(app_src ${EGO_APPS})
  get_filename_component(app ${app_src} NAME_WE)
  add_executable(${app} ${app_src})
  target_link_libraries(${app} PRIVATE egohumanoid_core ego_warnings)
  target_include_directories(${app} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/cpp/src)
  set_target_properties(${app} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)
endforeach()

# --- tests: every tests/cpp/test_*.cpp is one GoogleTest binary under ctest -------------------
enable_testing()
find_package(GTest REQUIRED)
include(GoogleTest)
file(GLOB EGO_TESTS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/tests/cpp/test_*.cpp)
list(FILTER EGO_TESTS EXCLUDE REGEX "/test_dds[a-z_]*\\.cpp$")         # DDS tests: see the DDS block
foreach(test_src ${EGO_TESTS})
  get_filename_component(test ${test_src} NAME_WE)
  add_executable(${test} ${test_src})
  target_link_libraries(${test} PRIVATE egohumanoid_core GTest::gtest_main ego_warnings)
  if(test MATCHES "^test_capi_")   # tests of the C ABI call the shared library's exported symbols
    target_link_libraries(${test} PRIVATE egohumanoid_c)
  endif()
  target_include_directories(${test} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/cpp/src)
  set_target_properties(${test} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/tests)
  gtest_discover_tests(${test} WORKING_DIRECTORY ${CMAKE_CURRENT_SOURCE_DIR} DISCOVERY_TIMEOUT 30)
endforeach()

# --- DDS bridge to the real G1 (Cyclone DDS C API, Debian's cyclonedds-dev + cyclonedds-tools) ----
# The types in idl/ are compiled to C by idlc at build time (build/ddsgen/, never committed). Without
# Cyclone DDS the rest of the project still builds; EGO_REQUIRE_DDS=ON makes its absence an error.
option(EGO_REQUIRE_DDS "fail the configure step when Cyclone DDS (cyclonedds-dev, idlc) is missing" OFF)
find_package(CycloneDDS QUIET)
find_program(DDS_IDLC idlc)
if(CycloneDDS_FOUND AND DDS_IDLC)
  enable_language(C)
  file(GLOB DDS_IDL_FILES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/idl/*.idl)
  set(DDS_GEN_OUT ${CMAKE_BINARY_DIR}/ddsgen)
  set(DDS_GEN_SOURCES "")
  foreach(idl ${DDS_IDL_FILES})
    get_filename_component(idl_name ${idl} NAME_WE)
    add_custom_command(
      OUTPUT ${DDS_GEN_OUT}/${idl_name}.c ${DDS_GEN_OUT}/${idl_name}.h
      COMMAND ${CMAKE_COMMAND} -E make_directory ${DDS_GEN_OUT}
      COMMAND ${DDS_IDLC} -l c -o ${DDS_GEN_OUT} ${idl}
      DEPENDS ${idl}
      COMMENT "idlc: C types for ${idl_name}.idl")
    list(APPEND DDS_GEN_SOURCES ${DDS_GEN_OUT}/${idl_name}.c)
  endforeach()
  add_library(ego_dds_types STATIC ${DDS_GEN_SOURCES})
  target_include_directories(ego_dds_types SYSTEM PUBLIC ${DDS_GEN_OUT})
  target_link_libraries(ego_dds_types PUBLIC CycloneDDS::ddsc)

  file(GLOB DDS_BRIDGE_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/cpp/src/dds_bridge/*.cpp)
  add_library(ego_dds_bridge_lib STATIC ${DDS_BRIDGE_SOURCES})
  target_include_directories(ego_dds_bridge_lib PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/cpp/src)
  target_link_libraries(ego_dds_bridge_lib PUBLIC egohumanoid_core ego_dds_types PRIVATE ego_warnings)

  file(GLOB EGO_DDS_APPS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/cpp/apps/ego_dds_*.cpp)
  foreach(app_src ${EGO_DDS_APPS})
    get_filename_component(app ${app_src} NAME_WE)
    add_executable(${app} ${app_src})
    target_link_libraries(${app} PRIVATE ego_dds_bridge_lib ego_warnings)
    set_target_properties(${app} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)
  endforeach()

  file(GLOB EGO_DDS_TESTS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/tests/cpp/test_dds*.cpp)
  foreach(test_src ${EGO_DDS_TESTS})
    get_filename_component(test ${test_src} NAME_WE)
    add_executable(${test} ${test_src})
    target_link_libraries(${test} PRIVATE ego_dds_bridge_lib GTest::gtest_main ego_warnings)
    set_target_properties(${test} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/tests)
    gtest_discover_tests(${test} WORKING_DIRECTORY ${CMAKE_CURRENT_SOURCE_DIR} DISCOVERY_TIMEOUT 30)
  endforeach()
elseif(EGO_REQUIRE_DDS)
  message(FATAL_ERROR "Cyclone DDS not found (need Debian's cyclonedds-dev and cyclonedds-tools): run scripts/setup.sh")
else()
  message(WARNING "Cyclone DDS not found: the DDS bridge (ego_dds_bridge) and its tests are not built. "
                  "Install cyclonedds-dev and cyclonedds-tools (scripts/setup.sh does).")
endif()
