# A consumer project of the installed package: find_package(urbandict) and nothing else.
cmake_minimum_required(VERSION 3.25)
project(urbandict_consumer LANGUAGES C)
find_package(urbandict 0.1 REQUIRED)
if(NOT urbandict_ABI_VERSION EQUAL 2)
  message(FATAL_ERROR "urbandict_ABI_VERSION is '${urbandict_ABI_VERSION}'")
endif()
add_executable(consumer consumer.c)
target_link_libraries(consumer PRIVATE urbandict::urbandict)
