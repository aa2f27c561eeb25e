#pragma once
// The release version, from CMake's project(VERSION) (generated into the build's version.cpp).
namespace urbandict {
const char* version_string() noexcept;
int version_number() noexcept;
}  // namespace urbandict
