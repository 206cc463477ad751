// ctrforce — how definitions are compiled. The headers are the whole library: a consumer that
// includes them gets every definition inline (the installed CMake package, ctrforce::core).
// The project's own targets (CLI, Python module, tests, benchmarks) define CTRFORCE_COMPILED
// and link the core compiled once (cpp/core/*.cpp): each header's non-trivial definitions then
// sit behind `#if !defined(CTRFORCE_COMPILED) || defined(CTRFORCE_DEFINE_<header>)` and only
// the source that defines the header's CTRFORCE_DEFINE_ macro compiles them, instead of every
// translation unit that includes it.
#pragma once

#if defined(CTRFORCE_COMPILED)
#define CTRFORCE_INLINE
#else
#define CTRFORCE_INLINE inline
#endif
