#include "service/ops/http_server.hpp"

#include <gtest/gtest.h>

#include <arpa/inet.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <string>
#include <vector>

namespace lanecast::service {
namespace {

using Clock = std::chrono::steady_clock;

HttpHandlers handlers(std::atomic<bool>& healthy) {
  HttpHandlers h;
  h.healthy = [&healthy](std::string& reason) {
    reason = "stalled";
    return healthy.load();
  };
  h.ready = [](std::string& reason) {
    reason = "no model";
    return false;
  };
  h.metrics = [] { return std::string("lanecast_up 1\n"); };
  return h;
}

int connect_to(int port) {
  const int fd = ::socket(AF_INET, SOCK_STREAM, 0);
  sockaddr_in addr{};
  addr.sin_family = AF_INET;
  addr.sin_port = htons(static_cast<std::uint16_t>(port));
  ::inet_pton(AF_INET, "127.0.0.1", &addr.sin_addr);
  if (::connect(fd, reinterpret_cast<sockaddr*>(&addr), sizeof addr) != 0) {
    ::close(fd);
    return -1;
  }
  return fd;
}

// One whole exchange: the request written at once, the answer read until the server closes.
std::string http_exchange(int port, const std::string& request) {
  const int fd = connect_to(port);
  if (fd < 0) return "";
  ::send(fd, request.data(), request.size(), MSG_NOSIGNAL);
  std::string answer;
  char buffer[4096];
  for (ssize_t n; (n = ::recv(fd, buffer, sizeof buffer, 0)) > 0;) {
    answer.append(buffer, static_cast<std::size_t>(n));
  }
  ::close(fd);
  return answer;
}

TEST(HttpServer, AnswersTheThreeEndpointsAndNothingElse) {
  std::atomic<bool> healthy{true};
  HttpServer server;
  ASSERT_TRUE(server.start("127.0.0.1", -1, handlers(healthy)).is_ok());
  const int port = server.port();
  ASSERT_GT(port, 0);
  EXPECT_EQ(http_exchange(port, "GET /healthz HTTP/1.1\r\nHost: x\r\n\r\n"),
            "HTTP/1.1 200 OK\r\nContent-Type: text/plain\r\nContent-Length: 3\r\nConnection: "
            "close\r\n\r\nok\n");
  healthy = false;
  EXPECT_NE(http_exchange(port, "GET /healthz HTTP/1.0\r\n\r\n").find("503 Service Unavailable"),
            std::string::npos);
  EXPECT_NE(http_exchange(port, "GET /readyz HTTP/1.1\r\n\r\n").find("\r\n\r\nno model\n"),
            std::string::npos);
  const std::string metrics = http_exchange(port, "GET /metrics?x=1 HTTP/1.1\r\n\r\n");
  EXPECT_NE(metrics.find("text/plain; version=0.0.4"), std::string::npos);
  EXPECT_NE(metrics.find("\r\n\r\nlanecast_up 1\n"), std::string::npos);
  const std::string head = http_exchange(port, "HEAD /metrics HTTP/1.1\r\n\r\n");
  EXPECT_NE(head.find("Content-Length: 14"), std::string::npos);
  EXPECT_EQ(head.find("lanecast_up"), std::string::npos);
  EXPECT_NE(http_exchange(port, "POST /metrics HTTP/1.1\r\n\r\n").find("405"), std::string::npos);
  EXPECT_NE(http_exchange(port, "GET /nope HTTP/1.1\r\n\r\n").find("404"), std::string::npos);
  EXPECT_NE(http_exchange(port, "garbage\r\n\r\n").find("400"), std::string::npos);
  EXPECT_NE(http_exchange(port, "GET /" + std::string(9000, 'a')).find("431"), std::string::npos);
}

// Clients that send their header a byte at a time hold nothing: /healthz is answered at once
// beside them, and each of them is cut off when its 2 s are over.
TEST(HttpServer, SlowClientsCannotStarveTheProbes) {
  std::atomic<bool> healthy{true};
  HttpServer server;
  ASSERT_TRUE(server.start("127.0.0.1", -1, handlers(healthy)).is_ok());
  std::vector<int> slow;
  for (int i = 0; i < 16; ++i) {
    const int fd = connect_to(server.port());
    ASSERT_GE(fd, 0);
    ::send(fd, "G", 1, MSG_NOSIGNAL);
    slow.push_back(fd);
  }
  for (int i = 0; i < 10; ++i) {
    const auto start = Clock::now();
    EXPECT_NE(http_exchange(server.port(), "GET /healthz HTTP/1.1\r\n\r\n").find("200 OK"),
              std::string::npos);
    EXPECT_LT(Clock::now() - start, std::chrono::milliseconds(500));
  }
  // Each slow one is closed by the server once its 2 s are over: a read waits for that end.
  for (const int fd : slow) {
    const timeval wait{5, 0};
    ::setsockopt(fd, SOL_SOCKET, SO_RCVTIMEO, &wait, sizeof wait);
    char c = 0;
    EXPECT_EQ(::recv(fd, &c, 1, 0), 0) << "a slow client kept its connection";
    ::close(fd);
  }
}

TEST(HttpServer, ASecondServerOnTheSamePortFailsToStart) {
  std::atomic<bool> healthy{true};
  HttpServer first;
  ASSERT_TRUE(first.start("127.0.0.1", -1, handlers(healthy)).is_ok());
  HttpServer second;
  const core::Status s = second.start("127.0.0.1", first.port(), handlers(healthy));
  EXPECT_EQ(s.message(), "http: cannot bind 127.0.0.1:" + std::to_string(first.port()) +
                             ": Address already in use (another lanecastd? choose another "
                             "http.port)");
  EXPECT_EQ(HttpServer().start("no.such.host.invalid", 0, handlers(healthy)).message(),
            "http.address: expected an IPv4 address or a host name, got 'no.such.host.invalid'");
}

}  // namespace
}  // namespace lanecast::service
