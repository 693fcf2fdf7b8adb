#pragma once
// A small HTTP/1.1 server (Boost.Beast) for the live view: GET only, no request bodies,
// bounded header size, connection count and idle time, so that a hostile or broken client
// gets an error status or a closed connection, never a crash or an unbounded buffer.
// It runs on the io_context it is given (the live view's own thread, see live_view.hpp).
#include <utility>  // before Asio: Boost 1.74 uses std::exchange without including it

#include <boost/asio.hpp>
#include <cstdint>
#include <functional>
#include <memory>
#include <string>

namespace uvdar::daemon {

struct HttpResponse {
  int status = 200;
  std::string content_type = "text/plain; charset=utf-8";
  std::shared_ptr<const std::string> body;  // shared: a PNG is served without a copy per client
};

struct HttpLimits {
  std::size_t max_header_bytes = 8192;  // request line + headers; more: 431
  int max_connections = 16;             // further connections are closed at once
  int idle_timeout_s = 15;
};

class HttpServer {
 public:
  // `handler` gets the request target (path and query) of every GET.
  using Handler = std::function<HttpResponse(const std::string& target)>;
  HttpServer(boost::asio::io_context& io, Handler handler, HttpLimits limits = {});
  ~HttpServer();

  // Binds and listens; an error message, or empty.
  std::string open(const std::string& bind, std::uint16_t port);
  void close();
  [[nodiscard]] std::uint16_t port() const { return port_; }

 private:
  class Session;
  void accept();

  boost::asio::io_context& io_;
  Handler handler_;
  HttpLimits limits_;
  boost::asio::ip::tcp::acceptor acceptor_;
  std::uint16_t port_ = 0;
  std::shared_ptr<int> sessions_ = std::make_shared<int>(0);  // open sessions (io thread only)
};

}  // namespace uvdar::daemon
