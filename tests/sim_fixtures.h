#pragma once
// Simulator options shared by the tests that render garage drives.

#include "core/params.h"

namespace firebot::testing {

// Half the simulator's resolution with the focal lengths and principal
// points halved: a quarter of the pixels, the same field of view. `frames`
// 0 is the whole drive.
inline Json half_resolution(int frames) {
  return {{"frames", frames}, {"width", 320},     {"height", 256},       {"fx", 204},           {"fy", 205},
          {"cx_left", 163},   {"cy_left", 129},   {"cx_right", 157.5},   {"cy_right", 126.5}};
}

}  // namespace firebot::testing
