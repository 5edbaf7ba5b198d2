# libFuzzer harnesses (TPTIO_FUZZ=ON, clang only). The libraries they link are compiled with
# -fsanitize=fuzzer-no-link,address,undefined by the top-level CMakeLists.txt; each harness is
# linked with -fsanitize=fuzzer (libFuzzer's main). Build only these targets: `tptio_fuzzers`.
# scripts/fuzz.sh configures, builds and runs them from fuzz/corpus/<harness>/.
set(TPTIO_FUZZERS fuzz_euroc_csv fuzz_trajectory fuzz_calibration_yaml fuzz_image fuzz_rosbag)
set(fuzz_libs_fuzz_euroc_csv tptio_data)
set(fuzz_libs_fuzz_trajectory tptio_results)
set(fuzz_libs_fuzz_calibration_yaml tptio_data)
set(fuzz_libs_fuzz_image tptio_data)
set(fuzz_libs_fuzz_rosbag tptio_data)

add_custom_target(tptio_fuzzers)
foreach(f ${TPTIO_FUZZERS})
  add_executable(${f} ${f}.cpp)
  target_link_libraries(${f} PRIVATE ${fuzz_libs_${f}})
  target_link_options(${f} PRIVATE -fsanitize=fuzzer)
  add_dependencies(tptio_fuzzers ${f})
endforeach()
