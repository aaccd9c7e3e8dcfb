# A short libFuzzer run of every file reader (tests/fuzz/*_fuzz.cpp, built by scripts/fuzz with clang): 5 s per
# target, seeds from data/ and tests/data/. Label "fuzz" (scripts/test leaves it out of the sanitizer pass: the
# targets carry their own ASan + UBSan). About 1 min when the targets are built, 2 min when they are not.
find_program(NODTAMP_FUZZ_CLANG NAMES clang++-14 clang++)
if(NODTAMP_FUZZ_CLANG)
  add_test(NAME fuzz_readers_short
           COMMAND ${CMAKE_COMMAND} -E env NODTAMP_FUZZ_CXX=${NODTAMP_FUZZ_CLANG}
                   ${PROJECT_SOURCE_DIR}/scripts/fuzz 5 ${CMAKE_CURRENT_BINARY_DIR}/fuzz-readers)
  set_tests_properties(fuzz_readers_short PROPERTIES LABELS fuzz TIMEOUT 900)
else()
  message(STATUS "nodtamp: clang++ not found; the reader fuzz test is not registered")
endif()
