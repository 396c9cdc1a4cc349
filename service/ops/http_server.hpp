// The HTTP endpoints containers and Prometheus use: /healthz (the process works: its ingestion
// loop is turning), /readyz (a model is loaded and DDS is up), /metrics (Prometheus text). GET
// and HEAD, one request per connection. One thread serves every connection without blocking
// (poll), and each connection has 2 s for its whole exchange, so slow or stalled clients cannot
// hold the endpoints: a probe is answered beside them. At most 256 connections, 64 from one
// address; more are closed at once. The port is bound exclusively (no SO_REUSEPORT): a second
// process on it fails to start. Binds to loopback unless configured otherwise.
#pragma once

#include <functional>
#include <memory>
#include <string>
#include <thread>

#include "core/status.hpp"

namespace lanecast::service {

struct HttpHandlers {
  std::function<bool(std::string&)> healthy;  // fills a reason when not
  std::function<bool(std::string&)> ready;
  std::function<std::string()> metrics;
};

class HttpServer {
 public:
  HttpServer();
  ~HttpServer();
  HttpServer(const HttpServer&) = delete;
  HttpServer& operator=(const HttpServer&) = delete;

  // Binds and starts serving; an error when the address or port cannot be bound. Port -1 picks a
  // free port (see port()).
  core::Status start(const std::string& address, int port, HttpHandlers handlers);
  void stop();
  int port() const { return port_; }

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
  std::thread thread_;
  int port_ = 0;
};

}  // namespace lanecast::service
