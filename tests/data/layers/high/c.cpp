#include "high/b.hpp"
#include "low/x_internal.hpp"
