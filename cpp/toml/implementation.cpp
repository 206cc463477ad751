// toml++'s implementation, compiled once into a wheel's core (CTRFORCE_PORTABLE): a wheel
// cannot link Debian's libtomlplusplus.so, and every other object keeps the shared library's
// compile options.
#define TOML_IMPLEMENTATION
#include <toml++/toml.h>
