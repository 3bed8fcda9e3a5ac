#include "ocelli/stream/stream_client.h"

namespace ocelli {

StreamClient::StreamClient(const StreamClientOptions& options)
    : options_(options), socket_(context_, zmq::socket_type::sub) {}

Result<std::unique_ptr<StreamClient>> StreamClient::Connect(const StreamClientOptions& options) {
  std::unique_ptr<StreamClient> c(new StreamClient(options));
  try {
    if (!options.server_public_z85.empty()) {
      MakeCurveClient(c->socket_, options.keys, options.server_public_z85);
    } else if (Status s = CheckEndpointSecurity(options.endpoint, true); !s.ok()) {
      return s;
    }
    c->socket_.set(zmq::sockopt::subscribe, "");
    c->socket_.set(zmq::sockopt::linger, 0);
    c->socket_.connect(options.endpoint);
  } catch (const zmq::error_t& e) {
    return Status::InvalidArgument(options.endpoint + ": " + e.what());
  }
  return c;
}

Result<std::optional<StreamFrameData>> StreamClient::Receive(int timeout_ms) {
  zmq::pollitem_t item{socket_.handle(), 0, ZMQ_POLLIN, 0};
  if (zmq::poll(&item, 1, std::chrono::milliseconds(timeout_ms)) <= 0)
    return std::optional<StreamFrameData>();
  zmq::message_t msg;
  if (!socket_.recv(msg, zmq::recv_flags::dontwait)) return std::optional<StreamFrameData>();
  Result<StreamFrameData> f = options_.json ? DecodeStreamJson(msg.to_string())
                                            : DecodeStreamProtobuf(msg.data(), msg.size());
  if (!f.ok()) return f.status();
  return std::optional<StreamFrameData>(std::move(*f));
}

}  // namespace ocelli
