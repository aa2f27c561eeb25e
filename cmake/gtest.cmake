find_package(GTest CONFIG REQUIRED)      # GTest::gtest GTest::gtest_main (Debian: libgtest-dev)
include(GoogleTest)
