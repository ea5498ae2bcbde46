// toml++'s implementation, compiled once here for every library and command
// that includes its header (the top-level CMakeLists.txt says why).
#define TOML_IMPLEMENTATION
#include <toml++/toml.h>
