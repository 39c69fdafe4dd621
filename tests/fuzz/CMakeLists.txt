# libFuzzer targets, one per file reader (fuzz_reader.cpp with JAMPACK_FUZZ_READER = 1..7); built
# only in the clang sanitizer build (scripts/sanitize.sh, bench/fuzz.sh). Seed inputs: corpus/<reader>.
set(JAMPACK_FUZZ_READERS jpk xyz data dump pairlocal xyzr radii)
set(k 1)
foreach(reader ${JAMPACK_FUZZ_READERS})
  add_executable(fuzz_${reader} fuzz_reader.cpp)
  target_compile_definitions(fuzz_${reader} PRIVATE JAMPACK_FUZZ_READER=${k})
  target_link_libraries(fuzz_${reader} PRIVATE jampack_lib)
  target_compile_options(fuzz_${reader} PRIVATE -Wall -Wextra ${JAMPACK_WERROR})
  target_link_options(fuzz_${reader} PRIVATE -fsanitize=fuzzer)
  math(EXPR k "${k} + 1")
endforeach()
