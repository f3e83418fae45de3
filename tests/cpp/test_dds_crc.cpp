// Unitree's LowCmd_/LowState_ CRC against known vectors: CRC-32/MPEG-2 (catalogue check value of
// "123456789" is 0x0376E6E7) over little-endian words fed as big-endian bytes.
#include <gtest/gtest.h>

#include <cstring>
#include <random>
#include <vector>

#include "dds_bridge/crc.hpp"

using namespace egohumanoid::dds;

namespace {
// Bytewise CRC-32/MPEG-2, written independently of crc32_words (different loop, byte input).
uint32_t mpeg2_bytes(const std::vector<uint8_t>& data) {
  uint32_t crc = 0xFFFFFFFFu;
  for (uint8_t b : data) {
    crc ^= static_cast<uint32_t>(b) << 24;
    for (int i = 0; i < 8; ++i) crc = (crc & 0x80000000u) ? (crc << 1) ^ 0x04C11DB7u : crc << 1;
  }
  return crc;
}
std::vector<uint8_t> big_endian(const uint32_t* w, std::size_t n) {
  std::vector<uint8_t> out;
  for (std::size_t i = 0; i < n; ++i)
    for (int s = 24; s >= 0; s -= 8) out.push_back(static_cast<uint8_t>(w[i] >> s));
  return out;
}
}  // namespace

TEST(DdsCrc, ReferenceImplementationMatchesCatalogue) {
  const char* s = "123456789";
  EXPECT_EQ(mpeg2_bytes(std::vector<uint8_t>(s, s + 9)), 0x0376E6E7u);
}

TEST(DdsCrc, KnownWordVectors) {
  const uint32_t w[] = {0x31323334u, 0x35363738u};  // "12345678" as big-endian bytes
  EXPECT_EQ(crc32_words(w, 2), 0x49E3C2FBu);
  const uint32_t v[] = {0xDEADBEEFu, 0x00000001u, 0x80000000u};
  EXPECT_EQ(crc32_words(v, 3), 0xE49D2AE0u);
  EXPECT_EQ(crc32_words(nullptr, 0), 0xFFFFFFFFu);  // init, no final XOR
}

TEST(DdsCrc, ZeroMessagesHaveKnownCrc) {
  unitree_hg_msg_dds__LowCmd_ cmd;
  std::memset(&cmd, 0, sizeof cmd);
  EXPECT_EQ(lowcmd_crc(cmd), 0xFE172F9Fu);  // 250 zero words
  unitree_hg_msg_dds__LowState_ st;
  std::memset(&st, 0, sizeof st);
  EXPECT_EQ(lowstate_crc(st), 0xD64BB04Au);  // 522 zero words
}

TEST(DdsCrc, WordCrcEqualsMpeg2OverBigEndianBytes) {
  std::mt19937 rng(7);
  for (int trial = 0; trial < 200; ++trial) {
    std::vector<uint32_t> w(1 + rng() % 300);
    for (auto& x : w) x = rng();
    EXPECT_EQ(crc32_words(w.data(), w.size()), mpeg2_bytes(big_endian(w.data(), w.size())));
  }
}

TEST(DdsCrc, CoversEveryFieldButTheCrcItself) {
  unitree_hg_msg_dds__LowCmd_ cmd;
  std::memset(&cmd, 0, sizeof cmd);
  cmd.motor_cmd[29].q = 1.0f;  // the arm_sdk weight
  const uint32_t a = lowcmd_crc(cmd);
  cmd.crc = 0x12345678u;
  EXPECT_EQ(lowcmd_crc(cmd), a);  // the crc word is not an input
  cmd.reserve[3] = 1;             // the last covered word is
  EXPECT_NE(lowcmd_crc(cmd), a);
  uint32_t words[250];
  cmd.reserve[3] = 0;
  std::memcpy(words, &cmd, sizeof words);
  EXPECT_EQ(a, mpeg2_bytes(big_endian(words, 250)));
}
