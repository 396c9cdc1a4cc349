#include "service/ops/http_server.hpp"

#include <chrono>

#include <httplib.h>

#include "service/ops/scheduling.hpp"
#include "service/ops/thread_name.hpp"

namespace lanecast::service {

struct HttpServer::Impl {
  httplib::Server server;
  HttpHandlers handlers;
};

HttpServer::HttpServer() : impl_(std::make_unique<Impl>()) {}
HttpServer::~HttpServer() { stop(); }

core::Status HttpServer::start(const std::string& address, int port, HttpHandlers handlers) {
  impl_->handlers = std::move(handlers);
  Impl* impl = impl_.get();
  const auto probe = [](const std::function<bool(std::string&)>& check) {
    return [check](const httplib::Request&, httplib::Response& response) {
      std::string reason;
      const bool ok = check(reason);
      response.status = ok ? 200 : 503;
      response.set_content(ok ? "ok\n" : reason + "\n", "text/plain");
    };
  };
  impl->server.Get("/healthz", probe(impl->handlers.healthy));
  impl->server.Get("/readyz", probe(impl->handlers.ready));
  impl->server.Get("/metrics", [impl](const httplib::Request&, httplib::Response& response) {
    response.set_content(impl->handlers.metrics(), "text/plain; version=0.0.4");
  });
  if (port < 0) {
    port_ = impl->server.bind_to_any_port(address);
    if (port_ <= 0) return core::Status::io_error("http: cannot bind " + address);
  } else {
    if (!impl->server.bind_to_port(address, port)) {
      return core::Status::io_error("http: cannot bind " + address + ":" + std::to_string(port));
    }
    port_ = port;
  }
  thread_ = std::thread([impl] {
    name_this_thread("lc-http");
    // Scrapes and probes (and the request threads this one starts) never delay a prediction.
    leave_real_time_scheduling();
    impl->server.listen_after_bind();
  });
  // httplib's stop() does nothing until the listening loop has started (is_running()), so a
  // stop() right after start() would leave the thread in accept() for good: wait for it.
  for (int i = 0; i < 2000 && !impl->server.is_running(); ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
  }
  return core::Status::ok();
}

void HttpServer::stop() {
  if (thread_.joinable()) {
    impl_->server.stop();
    thread_.join();
  }
}

}  // namespace lanecast::service
