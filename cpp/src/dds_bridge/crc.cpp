#include "dds_bridge/crc.hpp"

#include <cstring>

namespace egohumanoid::dds {

static_assert(sizeof(unitree_hg_msg_dds__LowCmd_) == kLowCmdBytes, "LowCmd_ layout differs from the robot's");
static_assert(sizeof(unitree_hg_msg_dds__LowState_) == kLowStateBytes, "LowState_ layout differs from the robot's");
static_assert(offsetof(unitree_hg_msg_dds__LowCmd_, crc) == kLowCmdBytes - 4, "crc is LowCmd_'s last word");
static_assert(offsetof(unitree_hg_msg_dds__LowState_, crc) == kLowStateBytes - 4, "crc is LowState_'s last word");

uint32_t crc32_words(const uint32_t* words, std::size_t n) noexcept {
  constexpr uint32_t kPoly = 0x04C11DB7u;
  uint32_t crc = 0xFFFFFFFFu;
  for (std::size_t i = 0; i < n; ++i) {
    const uint32_t w = words[i];
    for (int bit = 31; bit >= 0; --bit) {
      const bool top = (crc & 0x80000000u) != 0;
      const bool in = ((w >> bit) & 1u) != 0;
      crc <<= 1;
      if (top != in) crc ^= kPoly;
    }
  }
  return crc;
}

namespace {
template <class T>
uint32_t struct_crc(const T& m) noexcept {
  constexpr std::size_t n = (sizeof(T) >> 2) - 1;
  uint32_t words[n];
  std::memcpy(words, &m, n * 4);  // no aliasing through a cast
  return crc32_words(words, n);
}
}  // namespace

uint32_t lowcmd_crc(const unitree_hg_msg_dds__LowCmd_& m) noexcept { return struct_crc(m); }
uint32_t lowstate_crc(const unitree_hg_msg_dds__LowState_& m) noexcept { return struct_crc(m); }

}  // namespace egohumanoid::dds
