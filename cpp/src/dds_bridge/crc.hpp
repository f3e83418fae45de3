#pragma once
// Unitree's CRC of LowCmd_ / LowState_ (shared/reference/unitree_g1/dds_interface.md §5):
// CRC-32 with polynomial 0x04C11DB7, init 0xFFFFFFFF, MSB first over 32-bit words, no reflection,
// no final XOR; equal to CRC-32/MPEG-2 over each little-endian word fed as big-endian bytes.
// The input is the packed C struct's memory (padding included: zero the struct first), all words
// but the last (the crc field itself). Thread-safe, no allocation.

#include <cstddef>
#include <cstdint>

extern "C" {
#include "unitree_hg.h"
}

namespace egohumanoid::dds {

// CRC over n 32-bit words.
uint32_t crc32_words(const uint32_t* words, std::size_t n) noexcept;

// The crc field's value for a message: (sizeof >> 2) - 1 words of its memory (250 for LowCmd_,
// 522 for LowState_).
uint32_t lowcmd_crc(const unitree_hg_msg_dds__LowCmd_& m) noexcept;
uint32_t lowstate_crc(const unitree_hg_msg_dds__LowState_& m) noexcept;

// The C layout the robot uses (checked at compile time in crc.cpp).
inline constexpr std::size_t kLowCmdBytes = 1004;
inline constexpr std::size_t kLowStateBytes = 2092;

}  // namespace egohumanoid::dds
