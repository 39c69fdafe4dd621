// The translation unit that builds the test executables' shared precompiled header
// (tests/CMakeLists.txt: jampack_test_pch); it defines nothing.
