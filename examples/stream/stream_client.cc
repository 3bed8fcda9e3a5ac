// Reads ocelli's live stream (the protobuf endpoint) and prints every frame set's markers
// and bodies: a starting point for a C++ program that uses ocelli's results live.
//
//   stream_client tcp://127.0.0.1:7201 [frames]
//
// It needs only ZeroMQ (cppzmq) and the message schema, proto/stream.proto (compile it
// with protoc --cpp_out). docs/stream.md has the fields and the CURVE set-up.
#include <cstdio>
#include <cstdlib>
#include <string>
#include <zmq.hpp>

#include "ocelli/proto/stream.pb.h"

int main(int argc, char** argv) {
  if (argc < 2) {
    std::fprintf(stderr, "usage: %s tcp://HOST:PORT [frames]\n", argv[0]);
    return 2;
  }
  const long frames = argc > 2 ? std::atol(argv[2]) : 0;
  zmq::context_t context(1);
  zmq::socket_t socket(context, zmq::socket_type::sub);
  // A CURVE stream also needs: socket.set(zmq::sockopt::curve_secretkey, mine),
  // curve_publickey (mine) and curve_serverkey (the main's), before connect.
  socket.set(zmq::sockopt::subscribe, "");
  socket.connect(argv[1]);
  for (long received = 0; frames == 0 || received < frames; ++received) {
    zmq::message_t message;
    if (!socket.recv(message)) return 1;
    ocelli::stream::StreamFrame frame;
    if (!frame.ParseFromArray(message.data(), static_cast<int>(message.size()))) {
      std::fprintf(stderr, "not a stream frame (%zu bytes)\n", message.size());
      continue;
    }
    std::printf("frame %lld t=%.3fs", static_cast<long long>(frame.frame()), frame.time_s());
    for (const ocelli::stream::StreamMarker& m : frame.markers()) {
      std::printf(" %lld%s:(%.4f, %.4f, %.4f)", static_cast<long long>(m.id()),
                  m.predicted() ? "~" : "", m.position_mm().x(), m.position_mm().y(),
                  m.position_mm().z());
    }
    for (const ocelli::stream::StreamBody& b : frame.bodies()) {
      std::printf(" %s:(%.4f, %.4f, %.4f | %.6f %.6f %.6f %.6f)", b.name().c_str(),
                  b.position_mm().x(), b.position_mm().y(), b.position_mm().z(),
                  b.orientation().w(), b.orientation().x(), b.orientation().y(),
                  b.orientation().z());
    }
    std::printf("\n");
    std::fflush(stdout);
  }
  return 0;
}
