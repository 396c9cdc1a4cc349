// The HTTP endpoints containers and Prometheus use: /healthz (the process works: its ingestion
// loop is turning), /readyz (a model is loaded and DDS is up), /metrics (Prometheus text). Served
// by cpp-httplib on its own threads; binds to loopback unless configured otherwise.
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
