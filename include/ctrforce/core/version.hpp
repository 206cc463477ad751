#pragma once
namespace ctrforce {
// Single version source is pyproject.toml; CMake passes it as CTRFORCE_VERSION.
#ifndef CTRFORCE_VERSION
#define CTRFORCE_VERSION "0.0.0-dev"
#endif
inline const char* version() { return CTRFORCE_VERSION; }
}  // namespace ctrforce
