#include "ocelli/cluster/security.h"

#include <fcntl.h>
#include <spdlog/spdlog.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "ocelli/util/input_file.h"
#include "ocelli/util/string_util.h"
#include "ocelli/util/time.h"

namespace ocelli {
namespace {

constexpr size_t kZ85KeyLength = 40;

bool IsZ85Key(const std::string& s) {
  if (s.size() != kZ85KeyLength) return false;
  uint8_t decoded[32];
  return zmq_z85_decode(decoded, s.c_str()) != nullptr;
}

// Reads `key = "value"` lines of a key file.
Status ParseKeyFile(const std::string& path, std::string* public_key, std::string* secret_key) {
  if (Status s = CheckInputFile(path); !s.ok()) return s;
  std::string text;
  if (!ReadTextFile(path, &text)) return Status::NotFound(path + ": cannot read key file");
  int line_no = 0;
  for (const std::string& raw : Split(text, '\n')) {
    ++line_no;
    std::string line = Trim(raw);
    if (line.empty() || line[0] == '#') continue;
    const size_t eq = line.find('=');
    if (eq == std::string::npos) {
      return Status::InvalidArgument(path + ":" + std::to_string(line_no) +
                                     ": expected key = \"value\"");
    }
    const std::string key = Trim(line.substr(0, eq));
    std::string value = Trim(line.substr(eq + 1));
    if (value.size() >= 2 && value.front() == '"' && value.back() == '"') {
      value = value.substr(1, value.size() - 2);
    }
    if (!IsZ85Key(value)) {
      return Status::InvalidArgument(path + ":" + std::to_string(line_no) + ": '" + key +
                                     "' is not a 40-character Z85 key");
    }
    if (key == "public-key") {
      *public_key = value;
    } else if (key == "secret-key") {
      if (secret_key != nullptr) *secret_key = value;
    } else {
      return Status::InvalidArgument(path + ":" + std::to_string(line_no) + ": unknown key '" +
                                     key + "'");
    }
  }
  if (public_key->empty()) return Status::InvalidArgument(path + ": no public-key");
  return Status::Ok();
}

}  // namespace

Result<CurveKeyPair> GenerateCurveKeyPair() {
  char pub[41], sec[41];
  if (zmq_curve_keypair(pub, sec) != 0) {
    return Status::Internal(std::string("zmq_curve_keypair: ") + zmq_strerror(zmq_errno()) +
                            " (libzmq built without CURVE?)");
  }
  return CurveKeyPair{pub, sec};
}

Status WriteKeyPair(const std::string& dir, const std::string& name, const CurveKeyPair& keys) {
  if (name.empty() || name.find('/') != std::string::npos) {
    return Status::InvalidArgument("key name '" + name + "' must be a plain file name");
  }
  std::error_code ec;
  std::filesystem::create_directories(dir, ec);
  if (ec) return Status::IoError(dir + ": " + ec.message());
  const std::string key_path = dir + "/" + name + ".key";
  const std::string pub_path = dir + "/" + name + ".pub";
  // O_EXCL: never overwrite a key; mode 0600 from creation, so no window where the
  // secret is readable by others.
  const int fd = ::open(key_path.c_str(), O_WRONLY | O_CREAT | O_EXCL, 0600);
  if (fd < 0) return Status::IoError(key_path + ": " + std::strerror(errno));
  ::fchmod(fd, 0600);  // in case of an unusual umask
  const std::string secret_text = "# ocelli CURVE key pair '" + name +
                                  "': keep this file private\npublic-key = \"" + keys.public_z85 +
                                  "\"\nsecret-key = \"" + keys.secret_z85 + "\"\n";
  const bool ok = ::write(fd, secret_text.data(), secret_text.size()) ==
                  static_cast<ssize_t>(secret_text.size());
  ::close(fd);
  if (!ok) return Status::IoError(key_path + ": write failed");
  std::ofstream pub(pub_path, std::ios::trunc);
  pub << "# ocelli CURVE public key '" << name << "'\npublic-key = \"" << keys.public_z85 << "\"\n";
  if (!pub) return Status::IoError(pub_path + ": write failed");
  return Status::Ok();
}

Result<CurveKeyPair> ReadKeyPair(const std::string& path) {
  CurveKeyPair keys;
  Status s = ParseKeyFile(path, &keys.public_z85, &keys.secret_z85);
  if (!s.ok()) return s;
  if (keys.secret_z85.empty())
    return Status::InvalidArgument(path + ": no secret-key (a .pub file?)");
  struct stat st {};
  if (::stat(path.c_str(), &st) == 0 && (st.st_mode & 077) != 0) {
    spdlog::warn("{}: secret key file is readable by others (chmod 600 it)", path);
  }
  char derived[41];
  if (zmq_curve_public(derived, keys.secret_z85.c_str()) != 0 || keys.public_z85 != derived) {
    return Status::InvalidArgument(path + ": public-key does not belong to secret-key");
  }
  return keys;
}

Result<std::string> ReadPublicKey(const std::string& path) {
  std::string pub;
  std::string sec;
  Status s = ParseKeyFile(path, &pub, &sec);
  if (!s.ok()) return s;
  return pub;
}

Result<std::vector<AllowedKey>> ReadAllowList(const std::string& path) {
  std::vector<AllowedKey> out;
  std::error_code ec;
  if (std::filesystem::is_directory(path, ec)) {
    std::vector<std::filesystem::path> files;
    for (const auto& entry : std::filesystem::directory_iterator(path, ec)) {
      if (entry.path().extension() == ".pub") files.push_back(entry.path());
    }
    std::sort(files.begin(), files.end());
    for (const auto& f : files) {
      Result<std::string> key = ReadPublicKey(f.string());
      if (!key.ok()) return key.status();
      out.push_back({f.stem().string(), *key});
    }
  } else {
    std::string text;
    if (!ReadTextFile(path, &text)) return Status::NotFound(path + ": cannot read allow-list");
    int line_no = 0;
    for (const std::string& raw : Split(text, '\n')) {
      ++line_no;
      std::string line = Trim(raw.substr(0, raw.find('#')));
      if (line.empty()) continue;
      std::istringstream is(line);
      AllowedKey k;
      is >> k.name >> k.public_z85;
      if (!IsZ85Key(k.public_z85)) {
        return Status::InvalidArgument(path + ":" + std::to_string(line_no) +
                                       ": expected 'name <40-character Z85 public key>'");
      }
      out.push_back(k);
    }
  }
  if (out.empty()) return Status::InvalidArgument(path + ": allow-list holds no keys");
  return out;
}

bool IsLoopbackEndpoint(const std::string& endpoint) {
  if (StartsWith(endpoint, "ipc://") || StartsWith(endpoint, "inproc://")) return true;
  if (!StartsWith(endpoint, "tcp://")) return false;
  const std::string host = endpoint.substr(6, endpoint.rfind(':') - 6);
  return StartsWith(host, "127.") || host == "localhost" || host == "[::1]";
}

Status CheckEndpointSecurity(const std::string& endpoint, bool insecure) {
  if (!insecure) return Status::Ok();
  if (IsLoopbackEndpoint(endpoint)) return Status::Ok();
  return Status::InvalidArgument(
      "refusing plaintext (--insecure) on '" + endpoint +
      "': without CURVE only loopback addresses are allowed (tcp://127.0.0.1:PORT); "
      "make keys with `ocelli keys` and drop --insecure");
}

ZapHandler::ZapHandler(zmq::context_t& context, std::vector<AllowedKey> allowed)
    : socket_(context, zmq::socket_type::rep), allowed_(std::move(allowed)) {
  socket_.set(zmq::sockopt::linger, 0);
  socket_.bind("inproc://zeromq.zap.01");
}

void ZapHandler::HandleRequest() {
  // RFC 27: version, request id, domain, address, identity, mechanism, credentials...
  std::vector<zmq::message_t> frames;
  while (true) {
    zmq::message_t frame;
    if (!socket_.recv(frame, zmq::recv_flags::dontwait)) return;
    const bool more = frame.more();
    frames.push_back(std::move(frame));
    if (!more) break;
  }
  if (frames.size() < 6)
    return;  // not a ZAP request; REP would be stuck, but libzmq sends well-formed ones
  const std::string version = frames[0].to_string();
  const std::string request_id = frames[1].to_string();
  const std::string address = frames[3].to_string();
  const std::string mechanism = frames[5].to_string();
  std::string status_code = "400";
  std::string status_text = "unknown key";
  std::string user_id;
  std::string client_key = "?";
  if (mechanism == "CURVE" && frames.size() >= 7 && frames[6].size() == 32) {
    char z85[41];
    zmq_z85_encode(z85, static_cast<const uint8_t*>(frames[6].data()), 32);
    client_key = z85;
    for (const AllowedKey& k : allowed_) {
      if (k.public_z85 == client_key) {
        status_code = "200";
        status_text = "OK";
        user_id = k.name;
        break;
      }
    }
  } else {
    status_text = "CURVE required";
  }
  if (status_code == "200") {
    ++accepted_;
    spdlog::debug("zap: accepted '{}' from {}", user_id, address);
  } else {
    ++refused_;
    // A peer retrying (or flooding) is said once, then counted. The key is not logged:
    // it is the peer's own, and unknown keys are not worth a line each.
    if (std::optional<uint64_t> n = log_.Admit(address + " " + status_text, MonotonicNs())) {
      spdlog::warn("zap: refused connection from {} ({}): {}{}", address, mechanism, status_text,
                   *n > 1 ? " (" + std::to_string(*n) + " times since the last message)" : "");
    }
    std::lock_guard<std::mutex> lock(mutex_);
    recent_refusals_.push_back(address + " key " + client_key);
    if (recent_refusals_.size() > 8) recent_refusals_.erase(recent_refusals_.begin());
  }
  socket_.send(zmq::buffer(version), zmq::send_flags::sndmore);
  socket_.send(zmq::buffer(request_id), zmq::send_flags::sndmore);
  socket_.send(zmq::buffer(status_code), zmq::send_flags::sndmore);
  socket_.send(zmq::buffer(status_text), zmq::send_flags::sndmore);
  socket_.send(zmq::buffer(user_id), zmq::send_flags::sndmore);
  socket_.send(zmq::message_t(), zmq::send_flags::none);
}

std::vector<std::string> ZapHandler::recent_refusals() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return recent_refusals_;
}

void MakeCurveServer(zmq::socket_t& socket, const CurveKeyPair& keys) {
  socket.set(zmq::sockopt::curve_server, 1);
  socket.set(zmq::sockopt::curve_secretkey, keys.secret_z85);
  socket.set(zmq::sockopt::curve_publickey, keys.public_z85);
}

void MakeCurveClient(zmq::socket_t& socket, const CurveKeyPair& keys,
                     const std::string& server_public_z85) {
  socket.set(zmq::sockopt::curve_serverkey, server_public_z85);
  socket.set(zmq::sockopt::curve_publickey, keys.public_z85);
  socket.set(zmq::sockopt::curve_secretkey, keys.secret_z85);
}

}  // namespace ocelli
