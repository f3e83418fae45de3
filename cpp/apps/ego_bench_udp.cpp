// ego_bench_udp: the baseline for the LCM chunk latency: a raw UDP round trip on loopback between
// two threads of one process (blocking sockets, one datagram each way, the size of an action
// chunk), so the kernel and thread wake-up costs of the machine, as loaded now, are measured in the
// same run as the LCM path. Prints one JSON object:
//   {"udp_rtt_p50_us": ..., "udp_rtt_p99_us": ..., "udp_one_way_p50_us": ..., ...}
//
//   ego_bench_udp [--n 2000] [--bytes 3700]
#include <arpa/inet.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <thread>
#include <vector>

#include "loop/clock.hpp"

using egohumanoid::monotonic_us;

namespace {

int bound_socket(sockaddr_in& addr) {
  const int fd = socket(AF_INET, SOCK_DGRAM, 0);
  if (fd < 0) return -1;
  addr = {};
  addr.sin_family = AF_INET;
  addr.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  addr.sin_port = 0;
  socklen_t len = sizeof addr;
  if (bind(fd, reinterpret_cast<sockaddr*>(&addr), sizeof addr) != 0 ||
      getsockname(fd, reinterpret_cast<sockaddr*>(&addr), &len) != 0) {
    close(fd);
    return -1;
  }
  return fd;
}

double percentile(std::vector<double> v, double p) {
  if (v.empty()) return 0.0;
  const size_t k = std::min(v.size() - 1, static_cast<size_t>(p * static_cast<double>(v.size() - 1) + 0.5));
  std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(k), v.end());
  return v[k];
}

}  // namespace

int main(int argc, char** argv) {
  long n = 2000, bytes = 3700;
  for (int i = 1; i < argc; ++i) {
    const bool has = i + 1 < argc;
    if (!std::strcmp(argv[i], "--n") && has) n = std::atol(argv[++i]);
    else if (!std::strcmp(argv[i], "--bytes") && has) bytes = std::atol(argv[++i]);
    else {
      std::fprintf(stderr, "usage: ego_bench_udp [--n N] [--bytes B]\n");
      return 2;
    }
  }
  if (n < 10 || bytes < 8 || bytes > 65000) {
    std::fprintf(stderr, "ego_bench_udp: --n must be >= 10 and --bytes in [8, 65000]\n");
    return 2;
  }
  sockaddr_in a{}, b{};
  const int fa = bound_socket(a), fb = bound_socket(b);
  if (fa < 0 || fb < 0) {
    std::fprintf(stderr, "ego_bench_udp: cannot bind UDP sockets on loopback: %s\n", std::strerror(errno));
    return 1;
  }
  std::thread echo([&] {
    std::vector<char> buf(static_cast<size_t>(bytes));
    for (long i = 0; i < n; ++i) {
      sockaddr_in from{};
      socklen_t fl = sizeof from;
      const ssize_t r = recvfrom(fb, buf.data(), buf.size(), 0, reinterpret_cast<sockaddr*>(&from), &fl);
      if (r <= 0) return;
      sendto(fb, buf.data(), static_cast<size_t>(r), 0, reinterpret_cast<sockaddr*>(&from), fl);
    }
  });
  std::vector<char> buf(static_cast<size_t>(bytes), 'x');
  std::vector<double> rtt;
  rtt.reserve(static_cast<size_t>(n));
  for (long i = 0; i < n; ++i) {
    const int64_t t0 = monotonic_us();
    if (sendto(fa, buf.data(), buf.size(), 0, reinterpret_cast<sockaddr*>(&b), sizeof b) < 0) break;
    if (recv(fa, buf.data(), buf.size(), 0) <= 0) break;
    rtt.push_back(static_cast<double>(monotonic_us() - t0));
    usleep(200);  // not back-to-back: each round trip starts from sleeping threads, like a 20 Hz policy
  }
  echo.join();
  close(fa);
  close(fb);
  if (rtt.size() != static_cast<size_t>(n)) {
    std::fprintf(stderr, "ego_bench_udp: a round trip failed after %zu\n", rtt.size());
    return 1;
  }
  std::printf(
      "{\"udp_rtt_p50_us\": %.1f, \"udp_rtt_p99_us\": %.1f, \"udp_one_way_p50_us\": %.1f, "
      "\"udp_one_way_p99_us\": %.1f, \"udp_round_trips\": %ld, \"udp_bytes\": %ld}\n",
      percentile(rtt, 0.5), percentile(rtt, 0.99), percentile(rtt, 0.5) / 2, percentile(rtt, 0.99) / 2, n, bytes);
  return 0;
}
