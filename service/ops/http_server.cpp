#include "service/ops/http_server.hpp"

#include <arpa/inet.h>
#include <fcntl.h>
#include <netdb.h>
#include <netinet/in.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <cstring>
#include <vector>

#include "service/ops/scheduling.hpp"
#include "service/ops/thread_name.hpp"

namespace lanecast::service {

namespace {

using Clock = std::chrono::steady_clock;

constexpr std::size_t kMaxConnections = 256;
constexpr std::size_t kMaxPerPeer = 64;         // one host cannot take every slot
constexpr std::size_t kMaxRequestBytes = 8192;  // the request line and headers
constexpr auto kConnectionDeadline =
    std::chrono::seconds(2);  // to send a request, and take the answer

std::string status_text(int status) {
  switch (status) {
    case 200:
      return "OK";
    case 400:
      return "Bad Request";
    case 404:
      return "Not Found";
    case 405:
      return "Method Not Allowed";
    case 431:
      return "Request Header Fields Too Large";
    case 503:
      return "Service Unavailable";
    default:
      return "Error";
  }
}

std::string response(int status, const std::string& type, const std::string& body, bool head) {
  std::string r = "HTTP/1.1 " + std::to_string(status) + " " + status_text(status) +
                  "\r\nContent-Type: " + type +
                  "\r\nContent-Length: " + std::to_string(body.size()) +
                  "\r\nConnection: close\r\n\r\n";
  if (!head) r += body;
  return r;
}

}  // namespace

struct HttpServer::Impl {
  struct Connection {
    int fd = -1;
    std::uint32_t peer = 0;  // IPv4 address
    Clock::time_point deadline;
    std::string in;
    std::string out;
    std::size_t sent = 0;
    bool answered = false;
  };

  HttpHandlers handlers;
  int listen_fd = -1;
  int wake[2] = {-1, -1};  // a pipe: stop() writes, the loop wakes
  std::vector<Connection> connections;

  // The answer to a complete request head.
  std::string answer(const std::string& head) const;
  void accept_all();
  void read_from(Connection& c);
  void write_to(Connection& c);
  void run();
};

std::string HttpServer::Impl::answer(const std::string& head) const {
  const std::size_t line_end = head.find("\r\n");
  const std::string line = head.substr(0, line_end);
  const std::size_t s1 = line.find(' ');
  const std::size_t s2 = s1 == std::string::npos ? s1 : line.find(' ', s1 + 1);
  if (s2 == std::string::npos || line.compare(s2 + 1, 5, "HTTP/") != 0) {
    return response(400, "text/plain", "bad request line\n", false);
  }
  const std::string method = line.substr(0, s1);
  std::string path = line.substr(s1 + 1, s2 - s1 - 1);
  path = path.substr(0, path.find('?'));
  const bool head_only = method == "HEAD";
  if (method != "GET" && !head_only) {
    return response(405, "text/plain", "only GET and HEAD\n", false);
  }
  if (path == "/healthz" || path == "/readyz") {
    std::string reason;
    const bool ok = path == "/healthz" ? handlers.healthy(reason) : handlers.ready(reason);
    return response(ok ? 200 : 503, "text/plain", ok ? "ok\n" : reason + "\n", head_only);
  }
  if (path == "/metrics") {
    return response(200, "text/plain; version=0.0.4", handlers.metrics(), head_only);
  }
  return response(404, "text/plain", "not found: /healthz, /readyz, /metrics\n", head_only);
}

void HttpServer::Impl::accept_all() {
  for (;;) {
    sockaddr_in peer{};
    socklen_t len = sizeof peer;
    const int fd = ::accept4(listen_fd, reinterpret_cast<sockaddr*>(&peer), &len,
                             SOCK_NONBLOCK | SOCK_CLOEXEC);
    if (fd < 0) return;  // EAGAIN: none left (or a transient error: the next poll retries)
    std::size_t same_peer = 0;
    for (const Connection& c : connections) same_peer += c.peer == peer.sin_addr.s_addr ? 1U : 0U;
    if (connections.size() >= kMaxConnections || same_peer >= kMaxPerPeer) {
      ::close(fd);  // full: refused at once, never queued behind slow clients
      continue;
    }
    Connection c;
    c.fd = fd;
    c.peer = peer.sin_addr.s_addr;
    c.deadline = Clock::now() + kConnectionDeadline;
    connections.push_back(std::move(c));
  }
}

void HttpServer::Impl::read_from(Connection& c) {
  char buffer[4096];
  for (;;) {
    const ssize_t n = ::recv(c.fd, buffer, sizeof buffer, 0);
    if (n > 0) {
      c.in.append(buffer, static_cast<std::size_t>(n));
      if (c.in.size() > kMaxRequestBytes) break;
      continue;
    }
    if (n == 0 || (errno != EAGAIN && errno != EWOULDBLOCK && errno != EINTR)) {
      c.deadline = Clock::time_point::min();  // closed or failed: drop it
      return;
    }
    if (errno != EINTR) break;
  }
  if (c.in.size() > kMaxRequestBytes) {
    c.out = response(431, "text/plain", "request head longer than 8192 bytes\n", false);
  } else if (const std::size_t end = c.in.find("\r\n\r\n"); end != std::string::npos) {
    c.out = answer(c.in.substr(0, end));
  } else {
    return;  // more to come
  }
  c.answered = true;
  write_to(c);
}

void HttpServer::Impl::write_to(Connection& c) {
  while (c.sent < c.out.size()) {
    const ssize_t n = ::send(c.fd, c.out.data() + c.sent, c.out.size() - c.sent, MSG_NOSIGNAL);
    if (n > 0) {
      c.sent += static_cast<std::size_t>(n);
      continue;
    }
    if (n < 0 && (errno == EAGAIN || errno == EWOULDBLOCK || errno == EINTR)) return;
    c.deadline = Clock::time_point::min();
    return;
  }
  c.deadline = Clock::time_point::min();  // all sent: done
}

void HttpServer::Impl::run() {
  std::vector<pollfd> fds;
  for (;;) {
    fds.clear();
    fds.push_back({wake[0], POLLIN, 0});
    fds.push_back({listen_fd, POLLIN, 0});
    for (const Connection& c : connections) {
      fds.push_back({c.fd, static_cast<short>(c.answered ? POLLOUT : POLLIN), 0});
    }
    if (::poll(fds.data(), fds.size(), 100) < 0 && errno != EINTR) return;
    if (fds[0].revents != 0) return;  // stop()
    for (std::size_t i = 0; i < connections.size(); ++i) {
      const short events = fds[i + 2].revents;
      if (events == 0) continue;
      Connection& c = connections[i];
      if ((events & (POLLERR | POLLHUP | POLLNVAL)) != 0 && (events & POLLIN) == 0) {
        c.deadline = Clock::time_point::min();
      } else if (c.answered) {
        write_to(c);
      } else {
        read_from(c);
      }
    }
    // Every connection has one deadline for the whole exchange: a slow client loses its slot.
    const auto now = Clock::now();
    std::erase_if(connections, [now](const Connection& c) {
      if (c.deadline > now) return false;
      ::close(c.fd);
      return true;
    });
    if ((fds[1].revents & POLLIN) != 0) accept_all();
  }
}

HttpServer::HttpServer() : impl_(std::make_unique<Impl>()) {}
HttpServer::~HttpServer() { stop(); }

core::Status HttpServer::start(const std::string& address, int port, HttpHandlers handlers) {
  impl_->handlers = std::move(handlers);
  sockaddr_in addr{};
  addr.sin_family = AF_INET;
  addr.sin_port = htons(static_cast<std::uint16_t>(port < 0 ? 0 : port));
  if (::inet_pton(AF_INET, address.c_str(), &addr.sin_addr) != 1) {
    addrinfo hints{};
    hints.ai_family = AF_INET;
    addrinfo* found = nullptr;
    if (::getaddrinfo(address.c_str(), nullptr, &hints, &found) != 0 || found == nullptr) {
      return core::Status::invalid_argument(
          "http.address: expected an IPv4 address or a host name, got '" + address + "'");
    }
    addr.sin_addr = reinterpret_cast<const sockaddr_in*>(found->ai_addr)->sin_addr;
    ::freeaddrinfo(found);
  }
  const int fd = ::socket(AF_INET, SOCK_STREAM | SOCK_NONBLOCK | SOCK_CLOEXEC, 0);
  if (fd < 0) return core::Status::io_error(std::string("http: socket: ") + std::strerror(errno));
  // SO_REUSEADDR (a restart may bind at once), never SO_REUSEPORT: a second process on the
  // port must fail, not share it and answer half the scrapes.
  const int yes = 1;
  ::setsockopt(fd, SOL_SOCKET, SO_REUSEADDR, &yes, sizeof yes);
  if (::bind(fd, reinterpret_cast<sockaddr*>(&addr), sizeof addr) != 0 || ::listen(fd, 128) != 0) {
    const std::string why = std::strerror(errno);
    ::close(fd);
    return core::Status::io_error(
        "http: cannot bind " + address + ":" + std::to_string(port) + ": " + why +
        (why == std::strerror(EADDRINUSE) ? " (another lanecastd? choose another http.port)" : ""));
  }
  socklen_t len = sizeof addr;
  ::getsockname(fd, reinterpret_cast<sockaddr*>(&addr), &len);
  port_ = ntohs(addr.sin_port);
  impl_->listen_fd = fd;
  if (::pipe2(impl_->wake, O_CLOEXEC | O_NONBLOCK) != 0) {
    ::close(fd);
    return core::Status::io_error(std::string("http: pipe: ") + std::strerror(errno));
  }
  Impl* impl = impl_.get();
  thread_ = std::thread([impl] {
    name_this_thread("lc-http");
    // Scrapes and probes never delay a prediction.
    leave_real_time_scheduling();
    impl->run();
  });
  return core::Status::ok();
}

void HttpServer::stop() {
  if (!thread_.joinable()) return;
  const char byte = 1;
  [[maybe_unused]] const ssize_t n = ::write(impl_->wake[1], &byte, 1);
  thread_.join();
  for (Impl::Connection& c : impl_->connections) ::close(c.fd);
  impl_->connections.clear();
  for (int fd : {impl_->listen_fd, impl_->wake[0], impl_->wake[1]}) {
    if (fd >= 0) ::close(fd);
  }
  impl_->listen_fd = impl_->wake[0] = impl_->wake[1] = -1;
}

}  // namespace lanecast::service
