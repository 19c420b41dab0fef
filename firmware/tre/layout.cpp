// firmware/tre: see layout.hpp (shared structures) and docs/tre.md.
#include "firmware/tre/layout.hpp"
