cmake_minimum_required(VERSION 3.22)
project(tptio VERSION 0.1.0 DESCRIPTION "Thermal-inertial odometry (TP-TIO)" LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

option(TPTIO_BUILD_TESTS "Build the GoogleTest suite" ON)
option(TPTIO_BUILD_BENCH "Build the Google Benchmark executables" ON)
option(TPTIO_SANITIZE "Build with AddressSanitizer + UndefinedBehaviorSanitizer" OFF)

find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(Ceres 2.1 REQUIRED)
find_package(OpenCV 4 REQUIRED COMPONENTS core imgproc imgcodecs features2d video calib3d dnn)
find_package(yaml-cpp REQUIRED)
find_package(CLI11 REQUIRED)
find_package(Threads REQUIRED)

# ROS1 bag input without a ROS installation: Debian's rosbag_storage + sensor_msgs headers.
option(TPTIO_WITH_ROSBAG "Read/write ROS1 bags (librosbag-storage-dev, libsensor-msgs-dev)" ON)
set(TPTIO_ROSBAG_LIBS "")
if(TPTIO_WITH_ROSBAG)
  find_package(rosbag_storage QUIET)
  find_package(sensor_msgs QUIET)
  if(rosbag_storage_FOUND AND sensor_msgs_FOUND)
    add_library(tptio_rosbag_deps INTERFACE)
    target_include_directories(tptio_rosbag_deps SYSTEM INTERFACE ${rosbag_storage_INCLUDE_DIRS} ${sensor_msgs_INCLUDE_DIRS})
    # rosbag_storage's exported link line misses the ROS serialization libraries it uses.
    # bz2: data/bag_check.cpp decompresses bz2 chunks itself to check them (roslz4 comes with rosbag_storage).
    target_link_libraries(tptio_rosbag_deps INTERFACE ${rosbag_storage_LIBRARIES} rostime cpp_common roscpp_serialization bz2)
    target_compile_definitions(tptio_rosbag_deps INTERFACE TPTIO_HAVE_ROSBAG=1)
    set(TPTIO_ROSBAG_LIBS tptio_rosbag_deps)
    message(STATUS "tptio: ROS1 bag support ON")
  else()
    message(WARNING "tptio: rosbag_storage/sensor_msgs not found, ROS1 bag support OFF")
  endif()
endif()

add_compile_options(-Wall -Wextra -Wpedantic -Wno-unused-parameter)
if(TPTIO_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=undefined)
  add_link_options(-fsanitize=address,undefined)
endif()

# libFuzzer harnesses in fuzz/ (clang; use a separate build dir, see scripts/fuzz.sh). Every
# library is instrumented for coverage (fuzzer-no-link) and checked by ASan + UBSan.
option(TPTIO_FUZZ "Build the libFuzzer harnesses in fuzz/ (requires clang)" OFF)
if(TPTIO_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
    message(FATAL_ERROR "TPTIO_FUZZ needs clang (-DCMAKE_CXX_COMPILER=clang++), got ${CMAKE_CXX_COMPILER_ID}")
  endif()
  add_compile_options(-fsanitize=fuzzer-no-link,address,undefined -fno-sanitize-recover=undefined
                      -fno-omit-frame-pointer)
  add_link_options(-fsanitize=address,undefined)
endif()

# One static library per pipeline stage, sources globbed from src/tptio/<module>/.
# Dependencies flow one way: core -> camera -> data -> frontend/backend -> odometry -> app.
function(tptio_module name)
  cmake_parse_arguments(M "" "" "DEPS" ${ARGN})
  file(GLOB srcs CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/tptio/${name}/*.cpp)
  if(srcs)
    add_library(tptio_${name} STATIC ${srcs})
    target_include_directories(tptio_${name} PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/src)
    target_link_libraries(tptio_${name} PUBLIC ${M_DEPS})
  else()
    add_library(tptio_${name} INTERFACE)
    target_include_directories(tptio_${name} INTERFACE ${CMAKE_CURRENT_SOURCE_DIR}/src)
    target_link_libraries(tptio_${name} INTERFACE ${M_DEPS})
  endif()
endfunction()

tptio_module(core     DEPS Eigen3::Eigen Threads::Threads)
tptio_module(camera   DEPS tptio_core)
tptio_module(results  DEPS tptio_core)
tptio_module(data     DEPS tptio_camera yaml-cpp ${OpenCV_LIBS} ${TPTIO_ROSBAG_LIBS})
tptio_module(sim      DEPS tptio_data tptio_results ${OpenCV_LIBS})
tptio_module(frontend DEPS tptio_camera ${OpenCV_LIBS})
tptio_module(backend  DEPS tptio_camera Ceres::ceres)
tptio_module(odometry DEPS tptio_data tptio_frontend tptio_backend tptio_results)

file(GLOB app_srcs CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/tptio/app/*.cpp)
add_executable(tptio ${app_srcs})
target_link_libraries(tptio PRIVATE tptio_odometry tptio_sim CLI11::CLI11)
target_compile_definitions(tptio PRIVATE
  TPTIO_VERSION="${PROJECT_VERSION}"
  TPTIO_SOURCE_DIR="${CMAKE_CURRENT_SOURCE_DIR}")

if(TPTIO_BUILD_TESTS)
  find_package(GTest REQUIRED)
  enable_testing()
  include(GoogleTest)
  # One test executable per module, linked against that module only, so that work in
  # progress elsewhere does not block a module's tests. tests/app/ drives the tptio binary.
  foreach(m core camera data results sim frontend backend odometry app)
    file(GLOB tsrcs CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/tests/${m}/*.cpp)
    if(tsrcs)
      add_executable(test_${m} ${tsrcs})
      if(m STREQUAL "app")
        target_link_libraries(test_${m} PRIVATE tptio_odometry tptio_sim GTest::gtest GTest::gtest_main)
        add_dependencies(test_${m} tptio)
      else()
        target_link_libraries(test_${m} PRIVATE tptio_${m} GTest::gtest GTest::gtest_main)
      endif()
      target_compile_definitions(test_${m} PRIVATE
        TPTIO_SOURCE_DIR="${CMAKE_CURRENT_SOURCE_DIR}"
        TPTIO_BINARY="$<TARGET_FILE:tptio>")
      gtest_discover_tests(test_${m} DISCOVERY_MODE PRE_TEST DISCOVERY_TIMEOUT 60
        PROPERTIES LABELS ${m})
    endif()
  endforeach()
  # Python tests of the training package (tests/training/, incl. a --quick end-to-end training
  # run); skipped (exit 77) when the interpreter lacks torch/numpy/cv2.
  if(NOT Python3_EXECUTABLE)
    set(Python3_EXECUTABLE /usr/bin/python3)
  endif()
  add_test(NAME training.python
           COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/tests/training/run_training_tests.sh ${Python3_EXECUTABLE})
  set_tests_properties(training.python PROPERTIES LABELS training SKIP_RETURN_CODE 77 TIMEOUT 600)
endif()

if(TPTIO_BUILD_BENCH)
  find_package(benchmark REQUIRED)
  file(GLOB bsrcs CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/bench/*.cpp)
  foreach(b ${bsrcs})
    get_filename_component(bn ${b} NAME_WE)
    add_executable(${bn} ${b})
    target_link_libraries(${bn} PRIVATE tptio_odometry tptio_sim benchmark::benchmark)
    # Smoke run (every benchmark once, briefly): the fixtures still build and run. Timings are
    # read from a run by hand (see the file's header), not asserted.
    add_test(NAME ${bn}.smoke COMMAND ${bn} --benchmark_min_time=0.001)
    set_tests_properties(${bn}.smoke PROPERTIES LABELS bench TIMEOUT 120)
  endforeach()
endif()

if(TPTIO_FUZZ)
  add_subdirectory(fuzz)
endif()
