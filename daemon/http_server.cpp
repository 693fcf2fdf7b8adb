#include "daemon/http_server.hpp"

#include <boost/beast/core.hpp>
#include <boost/beast/http.hpp>
#include <array>
#include <chrono>
#include <optional>

namespace uvdar::daemon {

namespace asio = boost::asio;
namespace beast = boost::beast;
namespace http = beast::http;
using tcp = asio::ip::tcp;

class HttpServer::Session : public std::enable_shared_from_this<HttpServer::Session> {
 public:
  Session(tcp::socket socket, const Handler& handler, const HttpLimits& limits, std::shared_ptr<int> count)
      : stream_(std::move(socket)), buffer_(limits.max_header_bytes), handler_(handler), limits_(limits),
        count_(std::move(count)) {
    ++*count_;
  }
  ~Session() { --*count_; }

  void read() {
    parser_.emplace();
    parser_->header_limit(std::uint32_t(limits_.max_header_bytes));
    parser_->body_limit(0);
    stream_.expires_after(std::chrono::seconds(limits_.idle_timeout_s));
    http::async_read(stream_, buffer_, *parser_,
                     [self = shared_from_this()](beast::error_code ec, std::size_t) { self->on_read(ec); });
  }

 private:
  void on_read(beast::error_code ec) {
    if (ec == http::error::end_of_stream || ec == beast::error::timeout || ec == asio::error::operation_aborted ||
        ec == asio::error::connection_reset || ec == asio::error::eof) {
      shutdown();
      return;
    }
    if (ec == http::error::header_limit || ec == http::error::buffer_overflow) {
      reply_error(http::status::request_header_fields_too_large, "request header too large\n");
      return;
    }
    if (ec == http::error::body_limit || ec == http::error::unexpected_body) {
      reply_error(http::status::payload_too_large, "this server takes no request bodies\n");
      return;
    }
    if (ec) {
      reply_error(http::status::bad_request, "malformed request: " + ec.message() + "\n");
      return;
    }
    const auto& req = parser_->get();
    keep_alive_ = req.keep_alive();
    if (req.method() != http::verb::get) {
      res_ = {};
      res_.set(http::field::allow, "GET");
      send(http::status::method_not_allowed, "text/plain; charset=utf-8", "only GET is served\n");
      return;
    }
    HttpResponse r = handler_(std::string(req.target()));
    res_ = {};
    res_.result(http::int_to_status(unsigned(r.status)));
    res_.set(http::field::content_type, r.content_type);
    res_.set(http::field::cache_control, "no-store");
    body_ = std::move(r.body);
    write();
  }

  void reply_error(http::status status, std::string text) {
    keep_alive_ = false;  // the parser's state is unknown after an error
    drain_on_close_ = true;
    res_ = {};
    send(status, "text/plain; charset=utf-8", std::move(text));
  }

  void send(http::status status, const char* type, std::string text) {
    res_.result(status);
    res_.set(http::field::content_type, type);
    body_ = std::make_shared<const std::string>(std::move(text));
    write();
  }

  void write() {
    res_.version(11);
    res_.keep_alive(keep_alive_);
    res_.set(http::field::server, "uvdar-rx");
    res_.body() = body_ ? beast::span<const char>(body_->data(), body_->size()) : beast::span<const char>();
    res_.prepare_payload();
    http::async_write(stream_, res_, [self = shared_from_this()](beast::error_code ec, std::size_t) {
      if (!ec && self->drain_on_close_) {
        self->drain();
        return;
      }
      if (ec || !self->keep_alive_) {
        self->shutdown();
        return;
      }
      self->read();
    });
  }

  // After an error reply the client may still be sending (an oversized request): closing
  // with unread bytes would reset the connection and could destroy the reply in flight. So
  // stop sending, then read and discard (bounded in bytes and time) until the client closes.
  void drain() {
    beast::error_code ec;
    stream_.socket().shutdown(tcp::socket::shutdown_send, ec);
    stream_.expires_after(std::chrono::seconds(2));
    stream_.async_read_some(asio::buffer(scratch_), [self = shared_from_this()](beast::error_code e, std::size_t n) {
      self->drained_ += n;
      if (e || self->drained_ > kMaxDrain) {
        self->stream_.close();
        return;
      }
      self->drain();
    });
  }

  void shutdown() {
    beast::error_code ec;
    stream_.socket().shutdown(tcp::socket::shutdown_send, ec);
    stream_.close();
  }

  beast::tcp_stream stream_;
  beast::flat_buffer buffer_;
  const Handler& handler_;
  const HttpLimits& limits_;
  std::shared_ptr<int> count_;
  std::optional<http::request_parser<http::empty_body>> parser_;
  // The body is a view of body_, which the response keeps alive until written.
  http::response<http::span_body<const char>> res_;
  std::shared_ptr<const std::string> body_;
  bool keep_alive_ = false;
  bool drain_on_close_ = false;
  static constexpr std::size_t kMaxDrain = 1 << 20;
  std::size_t drained_ = 0;
  std::array<char, 4096> scratch_{};
};

HttpServer::HttpServer(asio::io_context& io, Handler handler, HttpLimits limits)
    : io_(io), handler_(std::move(handler)), limits_(limits), acceptor_(io) {}

HttpServer::~HttpServer() { close(); }

std::string HttpServer::open(const std::string& bind, std::uint16_t port) {
  boost::system::error_code ec;
  const tcp::endpoint local(asio::ip::make_address_v4(bind, ec), port);
  if (ec) return "web.bind '" + bind + "': " + ec.message();
  acceptor_.open(tcp::v4(), ec);
  if (!ec) acceptor_.set_option(asio::socket_base::reuse_address(true), ec);
  if (!ec) acceptor_.bind(local, ec);
  if (!ec) acceptor_.listen(asio::socket_base::max_listen_connections, ec);
  if (ec)
    return "cannot listen on TCP " + bind + ":" + std::to_string(port) + " for the live view: " + ec.message() +
           " (change web.port, or set web.enabled = false)";
  port_ = acceptor_.local_endpoint().port();
  accept();
  return {};
}

void HttpServer::close() {
  boost::system::error_code ec;
  acceptor_.close(ec);
}

void HttpServer::accept() {
  acceptor_.async_accept(asio::make_strand(io_), [this](boost::system::error_code ec, tcp::socket socket) {
    if (ec == asio::error::operation_aborted) return;
    if (!ec) {
      if (*sessions_ >= limits_.max_connections) {
        socket.close(ec);  // over the limit: no buffers for it
      } else {
        std::make_shared<Session>(std::move(socket), handler_, limits_, sessions_)->read();
      }
    }
    accept();
  });
}

}  // namespace uvdar::daemon
