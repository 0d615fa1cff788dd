// The translation unit that builds the tests' shared precompiled header (spb_test_pch in
// tests/CMakeLists.txt); the header list is there.
