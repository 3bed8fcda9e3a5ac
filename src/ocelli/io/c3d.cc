#include "ocelli/io/c3d.h"

// GCC 12 reports a false -Wrestrict inside std::string concatenation at -O3 (GCC bug 105329).
#pragma GCC diagnostic ignored "-Wrestrict"

#include <fcntl.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <unordered_set>

#include "ocelli/util/atomic_file.h"
#include "ocelli/util/input_file.h"

namespace ocelli {
namespace {

constexpr int kBlock = 512;
constexpr uint8_t kIntelProcessor = 84;

class Buffer {
 public:
  void U8(uint8_t v) { bytes_.push_back(v); }
  void I8(int8_t v) { bytes_.push_back(static_cast<uint8_t>(v)); }
  void I16(int16_t v) {
    U8(static_cast<uint8_t>(v & 0xff));
    U8(static_cast<uint8_t>((v >> 8) & 0xff));
  }
  void F32(float f) {
    uint32_t u;
    std::memcpy(&u, &f, 4);
    for (int k = 0; k < 4; ++k) U8(static_cast<uint8_t>((u >> (8 * k)) & 0xff));
  }
  void Str(const std::string& s) {
    for (char c : s) U8(static_cast<uint8_t>(c));
  }
  void PadTo(size_t n) { bytes_.resize(n, 0); }
  size_t size() const { return bytes_.size(); }
  std::vector<uint8_t>& bytes() { return bytes_; }
  void PatchI16(size_t at, int16_t v) {
    bytes_[at] = static_cast<uint8_t>(v & 0xff);
    bytes_[at + 1] = static_cast<uint8_t>((v >> 8) & 0xff);
  }

 private:
  std::vector<uint8_t> bytes_;
};

// Writes the parameter section's groups and parameters. Each record's "offset to next"
// counts from the offset field itself to the next record's first byte.
class ParameterWriter {
 public:
  explicit ParameterWriter(Buffer* buf) : buf_(buf) {}

  void Group(int id, const std::string& name, const std::string& desc) {
    Begin(static_cast<int8_t>(-id), name);
    buf_->U8(static_cast<uint8_t>(desc.size()));
    buf_->Str(desc);
  }
  void Int16(int group, const std::string& name, int16_t v, const std::string& desc) {
    Begin(static_cast<int8_t>(group), name);
    buf_->I8(2);
    buf_->U8(0);
    buf_->I16(v);
    End(desc);
  }
  void Float(int group, const std::string& name, float v, const std::string& desc) {
    Begin(static_cast<int8_t>(group), name);
    buf_->I8(4);
    buf_->U8(0);
    buf_->F32(v);
    End(desc);
  }
  void String(int group, const std::string& name, const std::string& v, const std::string& desc) {
    Begin(static_cast<int8_t>(group), name);
    buf_->I8(-1);
    buf_->U8(1);
    buf_->U8(static_cast<uint8_t>(v.size()));
    buf_->Str(v);
    End(desc);
  }
  // A 2-D char array: `strings` padded to a common width.
  void Strings(int group, const std::string& name, const std::vector<std::string>& strings,
               const std::string& desc, size_t fixed_width = 0) {
    size_t width = std::max<size_t>(1, fixed_width);
    for (const auto& s : strings) width = std::max(width, s.size());
    Begin(static_cast<int8_t>(group), name);
    buf_->I8(-1);
    buf_->U8(2);
    buf_->U8(static_cast<uint8_t>(width));
    buf_->U8(static_cast<uint8_t>(strings.size()));
    for (const auto& s : strings) {
      std::string p = s.substr(0, width);
      p.resize(width, ' ');
      buf_->Str(p);
    }
    End(desc);
  }
  // A 1-D array of two 16-bit words.
  void Int16Pair(int group, const std::string& name, int16_t a, int16_t b,
                 const std::string& desc) {
    Begin(static_cast<int8_t>(group), name);
    buf_->I8(2);
    buf_->U8(1);
    buf_->U8(2);
    buf_->I16(a);
    buf_->I16(b);
    End(desc);
  }
  // Terminates the list: the last record points at a zero record.
  void Finish() {
    Patch();
    buf_->U8(0);
    buf_->U8(0);
    buf_->I16(0);
  }

 private:
  void Begin(int8_t id, const std::string& name) {
    Patch();
    buf_->I8(static_cast<int8_t>(name.size()));
    buf_->I8(id);
    buf_->Str(name);
    offset_at_ = buf_->size();
    buf_->I16(0);  // patched when the next record starts
  }
  void End(const std::string& desc) {
    buf_->U8(static_cast<uint8_t>(desc.size()));
    buf_->Str(desc);
  }
  void Patch() {
    if (offset_at_ != 0)
      buf_->PatchI16(offset_at_, static_cast<int16_t>(buf_->size() - offset_at_));
  }

  Buffer* buf_;
  size_t offset_at_ = 0;
};

// Everything before the data: the header block and the parameter blocks. `labels` and
// `descriptions` hold one entry per point slot; widths of 0 fit the strings, fixed widths
// keep the size of the section the same however the labels change (the streaming writer
// rewrites it in place).
struct Head {
  std::vector<uint8_t> bytes;  // a whole number of blocks
  int data_start_block = 0;
};

void LabelParams(ParameterWriter* pw, const std::string& name,
                 const std::vector<std::string>& strings, size_t width, const std::string& desc) {
  // A dimension is one byte, so more than 255 strings continue in NAME2, NAME3, ... (the
  // convention of Vicon, ezc3d and btk).
  for (size_t at = 0, part = 1; at < strings.size() || part == 1; at += 255, ++part) {
    const std::vector<std::string> chunk(strings.begin() + std::min(at, strings.size()),
                                         strings.begin() + std::min(at + 255, strings.size()));
    pw->Strings(1, part == 1 ? name : name + std::to_string(part), chunk, desc, width);
  }
}

Head EncodeHead(const std::vector<std::string>& labels,
                const std::vector<std::string>& descriptions, int64_t nframes, double frame_rate_hz,
                size_t label_width, size_t description_width) {
  const auto npoints = static_cast<int16_t>(labels.size());
  // The header's last frame and POINT:FRAMES are 16-bit; longer files give 65535 there
  // and the count in TRIAL:ACTUAL_END_FIELD (two words, low first), as Vicon does.
  const auto frames16 =
      static_cast<int16_t>(static_cast<uint16_t>(std::min<int64_t>(nframes, 65535)));
  Buffer params;
  params.U8(1);
  params.U8(0x50);
  params.U8(0);  // number of parameter blocks, patched below
  params.U8(kIntelProcessor);
  ParameterWriter pw(&params);
  pw.Group(1, "POINT", "3-D point parameters");
  pw.Int16(1, "USED", npoints, "number of points");
  pw.Int16(1, "FRAMES", frames16, "number of frames");
  pw.Float(1, "SCALE", -1.0f, "negative: float data");
  pw.Float(1, "RATE", static_cast<float>(frame_rate_hz), "frame rate, Hz");
  const size_t data_start_at_param = params.size();
  pw.Int16(1, "DATA_START", 0, "first block of the data section");
  pw.String(1, "UNITS", "mm", "units of the 3-D data");
  LabelParams(&pw, "LABELS", labels, label_width, "marker labels");
  LabelParams(&pw, "DESCRIPTIONS", descriptions, description_width, "marker descriptions");
  pw.Group(2, "ANALOG", "analog parameters");
  pw.Int16(2, "USED", 0, "number of analog channels");
  pw.Float(2, "RATE", 0.0f, "analog rate");
  pw.Group(3, "MANUFACTURER", "who wrote the file");
  pw.String(3, "COMPANY", "ocelli", "");
  pw.String(3, "SOFTWARE", "ocelli 0.1.0", "");
  pw.Group(4, "TRIAL", "frame range beyond 65535 frames");
  pw.Int16Pair(4, "ACTUAL_START_FIELD", 1, 0, "first frame (low, high word)");
  pw.Int16Pair(4, "ACTUAL_END_FIELD", static_cast<int16_t>(nframes & 0xffff),
               static_cast<int16_t>((nframes >> 16) & 0xffff), "last frame (low, high word)");
  pw.Finish();
  const int param_blocks = static_cast<int>((params.size() + kBlock - 1) / kBlock);
  params.PadTo(static_cast<size_t>(param_blocks) * kBlock);
  params.bytes()[2] = static_cast<uint8_t>(param_blocks);
  Head head;
  head.data_start_block = 2 + param_blocks;  // blocks are numbered from 1
  // DATA_START's value sits after: name len(1) id(1) name(10) offset(2) type(1) dims(1).
  params.PatchI16(data_start_at_param + 2 + 10 + 2 + 2,
                  static_cast<int16_t>(head.data_start_block));

  Buffer header;
  header.U8(2);
  header.U8(0x50);
  header.I16(npoints);
  header.I16(0);         // analog measurements per frame
  header.I16(1);         // first frame
  header.I16(frames16);  // last frame
  header.I16(10);        // max interpolation gap
  header.F32(-1.0f);     // scale: float data
  header.I16(static_cast<int16_t>(head.data_start_block));
  header.I16(0);  // analog samples per frame
  header.F32(static_cast<float>(frame_rate_hz));
  header.PadTo(kBlock);
  head.bytes = std::move(header.bytes());
  head.bytes.insert(head.bytes.end(), params.bytes().begin(), params.bytes().end());
  return head;
}

constexpr size_t kPointBytes = 16;

// One point's four float32 words: X, Y, Z and the residual word (-1: not seen).
void EncodePoint(const TrackRow* r, uint8_t* out) {
  float w[4] = {0, 0, 0, -1.0f};
  if (r) {
    const int residual = std::clamp(static_cast<int>(std::lround(r->residual_px * 10)), 0, 255);
    const int mask = r->n_cameras >= 8 ? 0xff : ((1 << std::max(0, r->n_cameras)) - 1);
    w[0] = static_cast<float>(r->p_mm.x());
    w[1] = static_cast<float>(r->p_mm.y());
    w[2] = static_cast<float>(r->p_mm.z());
    w[3] = static_cast<float>((mask << 8) | residual);
  }
  for (int k = 0; k < 4; ++k) {
    uint32_t u;
    std::memcpy(&u, &w[k], 4);
    for (int b = 0; b < 4; ++b) out[4 * k + b] = static_cast<uint8_t>((u >> (8 * b)) & 0xff);
  }
}

std::string Label(int64_t id) { return "M" + std::to_string(id); }
std::string Description(int64_t id) { return "ocelli marker " + std::to_string(id); }

// Fixed widths of the streaming writer: any int64 id fits.
constexpr size_t kLabelWidth = 20, kDescriptionWidth = 34;

Status CheckLimits(const std::string& path, size_t points, int64_t nframes) {
  if (points > static_cast<size_t>(kC3dMaxPoints)) {
    return Status::InvalidArgument(path + ": " + std::to_string(points) +
                                   " markers, a C3D file of ocelli holds at most " +
                                   std::to_string(kC3dMaxPoints));
  }
  if (nframes > kC3dMaxFrames) {
    return Status::InvalidArgument(path + ": " + std::to_string(nframes) +
                                   " frames from first to last, a C3D file holds at most " +
                                   std::to_string(kC3dMaxFrames));
  }
  return Status::Ok();
}

Status WriteAll(int fd, const uint8_t* data, size_t n, off_t at) {
  while (n > 0) {
    const ssize_t w = ::pwrite(fd, data, n, at);
    if (w < 0 && errno == EINTR) continue;
    if (w <= 0) return Status::IoError(std::strerror(w < 0 ? errno : ENOSPC));
    data += w;
    n -= static_cast<size_t>(w);
    at += w;
  }
  return Status::Ok();
}

// The whole file at `path` (not atomically: callers give a temporary path). `capacity`
// point slots (>= the markers in `rows`; the spare ones never seen).
// `name`: the path messages give (`path` may be a temporary file).
Status WriteC3dFile(const std::string& path, const std::string& name,
                    const std::vector<TrackRow>& rows, double frame_rate_hz, size_t capacity,
                    bool fixed_widths, int64_t* first_frame, std::vector<int64_t>* ids_out) {
  std::vector<int64_t> ids;
  std::unordered_set<int64_t> seen;
  std::map<int64_t, std::map<int64_t, const TrackRow*>> by_frame;
  for (const TrackRow& r : rows) {
    if (seen.insert(r.id).second) ids.push_back(r.id);
    by_frame[r.frame][r.id] = &r;
  }
  const int64_t first = by_frame.empty() ? 0 : by_frame.begin()->first;
  const int64_t last = by_frame.empty() ? -1 : by_frame.rbegin()->first;
  const int64_t nframes = last - first + 1;
  capacity = std::max(capacity, ids.size());
  if (Status s = CheckLimits(name, capacity, nframes); !s.ok()) return s;
  std::vector<std::string> labels, descriptions;
  for (size_t k = 0; k < capacity; ++k) {
    labels.push_back(k < ids.size() ? Label(ids[k]) : "UNUSED" + std::to_string(k + 1));
    descriptions.push_back(k < ids.size() ? Description(ids[k]) : "no marker yet");
  }
  const Head head =
      EncodeHead(labels, descriptions, nframes, frame_rate_hz, fixed_widths ? kLabelWidth : 0,
                 fixed_widths ? kDescriptionWidth : 0);
  std::map<int64_t, size_t> slot_of;
  for (size_t k = 0; k < ids.size(); ++k) slot_of[ids[k]] = k;

  const int fd = ::open(path.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  if (fd < 0)
    return Status::IoError(name + ": cannot be opened for writing: " + std::strerror(errno));
  Status s = WriteAll(fd, head.bytes.data(), head.bytes.size(), 0);
  off_t at = static_cast<off_t>(head.bytes.size());
  // Frame by frame, in chunks, so a long file never sits in memory whole.
  std::vector<uint8_t> chunk;
  const size_t frame_bytes = capacity * kPointBytes;
  for (int64_t f = first; s.ok() && f <= last; ++f) {
    const size_t base = chunk.size();
    chunk.resize(base + frame_bytes);
    const auto it = by_frame.find(f);
    for (size_t k = 0; k < capacity; ++k) {
      const TrackRow* r = nullptr;
      if (it != by_frame.end() && k < ids.size()) {
        const auto jt = it->second.find(ids[k]);
        if (jt != it->second.end()) r = jt->second;
      }
      EncodePoint(r, chunk.data() + base + k * kPointBytes);
    }
    if (chunk.size() >= (1u << 20) || f == last) {
      s = WriteAll(fd, chunk.data(), chunk.size(), at);
      at += static_cast<off_t>(chunk.size());
      chunk.clear();
    }
  }
  if (s.ok() && !fixed_widths) {
    // Readers of the exchange format expect the data padded to whole blocks.
    const size_t pad = (kBlock - static_cast<size_t>(at) % kBlock) % kBlock;
    const std::vector<uint8_t> zeros(pad, 0);
    s = WriteAll(fd, zeros.data(), pad, at);
  }
  if (::close(fd) != 0 && s.ok()) s = Status::IoError(std::strerror(errno));
  if (!s.ok()) return Status::IoError(name + ": write failed: " + s.message());
  if (first_frame) *first_frame = first;
  if (ids_out) *ids_out = ids;
  return Status::Ok();
}

}  // namespace

Status WriteC3d(const std::string& path, const std::vector<TrackRow>& rows, double frame_rate_hz) {
  if (!(frame_rate_hz > 0) || !std::isfinite(frame_rate_hz))
    return Status::InvalidArgument(path + ": frame rate must be positive");
  return WriteFileAtomically(path, [&](const std::string& tmp) {
    return WriteC3dFile(tmp, path, rows, frame_rate_hz, 0, false, nullptr, nullptr);
  });
}

C3dStreamWriter::C3dStreamWriter(std::string path, double frame_rate_hz)
    : path_(std::move(path)), frame_rate_hz_(frame_rate_hz) {}

C3dStreamWriter::~C3dStreamWriter() {
  if (fd_ >= 0) ::close(fd_);
}

Result<std::unique_ptr<C3dStreamWriter>> C3dStreamWriter::Create(const std::string& path,
                                                                 double frame_rate_hz) {
  if (!(frame_rate_hz > 0) || !std::isfinite(frame_rate_hz))
    return Status::InvalidArgument(path + ": frame rate must be positive");
  std::unique_ptr<C3dStreamWriter> w(new C3dStreamWriter(path, frame_rate_hz));
  if (Status s = w->Relayout({}); !s.ok()) return s;
  return w;
}

Status C3dStreamWriter::Relayout(const std::vector<TrackRow>& all_rows) {
  size_t capacity = 16;
  while (capacity < ids_.size()) capacity *= 2;
  capacity = std::min(capacity, std::max(ids_.size(), static_cast<size_t>(kC3dMaxPoints)));
  int64_t first = 0;
  std::vector<int64_t> ids;
  Status s = WriteFileAtomically(path_, [&](const std::string& tmp) {
    return WriteC3dFile(tmp, path_, all_rows, frame_rate_hz_, capacity, true, &first, &ids);
  });
  if (!s.ok()) return s;
  if (fd_ >= 0) ::close(fd_);
  fd_ = ::open(path_.c_str(), O_WRONLY | O_CLOEXEC);
  if (fd_ < 0) return Status::IoError(path_ + ": cannot be reopened: " + std::strerror(errno));
  capacity_ = capacity;
  ids_ = ids;
  slot_.clear();
  for (size_t k = 0; k < ids_.size(); ++k) slot_[ids_[k]] = k;
  first_frame_ = first;
  nframes_ = all_rows.empty() ? 0 : [&] {
    int64_t lo = all_rows.front().frame, hi = lo;
    for (const TrackRow& r : all_rows) lo = std::min(lo, r.frame), hi = std::max(hi, r.frame);
    return hi - lo + 1;
  }();
  data_offset_ = static_cast<off_t>(HeadBytes());
  return Status::Ok();
}

size_t C3dStreamWriter::HeadBytes() const {
  // Fixed widths: the size depends on the number of slots only.
  const std::vector<std::string> labels(capacity_), descriptions(capacity_);
  return EncodeHead(labels, descriptions, 0, frame_rate_hz_, kLabelWidth, kDescriptionWidth)
      .bytes.size();
}

Status C3dStreamWriter::Append(const std::vector<TrackRow>& rows,
                               const std::vector<TrackRow>& all_rows) {
  if (!error_.ok()) return error_;
  if (rows.empty()) return Status::Ok();
  // Markers beyond the slots, or a frame before the first: the file is laid out anew
  // (slots double, so this happens a few times in a recording).
  bool relayout = nframes_ == 0;
  int64_t lo = rows.front().frame, hi = lo;
  std::vector<int64_t> new_ids;
  for (const TrackRow& r : rows) {
    lo = std::min(lo, r.frame);
    hi = std::max(hi, r.frame);
    if (!slot_.count(r.id) && std::find(new_ids.begin(), new_ids.end(), r.id) == new_ids.end())
      new_ids.push_back(r.id);
  }
  if (lo < first_frame_ || ids_.size() + new_ids.size() > capacity_) relayout = true;
  Status s;
  if (relayout) {
    ids_.insert(ids_.end(), new_ids.begin(), new_ids.end());
    s = CheckLimits(path_, ids_.size(), 0);
    if (s.ok()) s = Relayout(all_rows);
  } else {
    for (int64_t id : new_ids) {
      slot_[id] = ids_.size();
      ids_.push_back(id);
    }
    s = CheckLimits(path_, ids_.size(), hi - first_frame_ + 1);
    const size_t frame_bytes = capacity_ * kPointBytes;
    // New frames first as "not seen", then each row into its slot.
    std::vector<uint8_t> empty;
    while (s.ok() && first_frame_ + nframes_ <= hi) {
      const int64_t n = std::min<int64_t>(hi - (first_frame_ + nframes_) + 1, 4096);
      empty.resize(static_cast<size_t>(n) * frame_bytes);
      for (size_t k = 0; k < empty.size(); k += kPointBytes) EncodePoint(nullptr, &empty[k]);
      s = WriteAll(fd_, empty.data(), empty.size(),
                   data_offset_ + static_cast<off_t>(nframes_) * static_cast<off_t>(frame_bytes));
      if (s.ok()) nframes_ += n;
    }
    for (const TrackRow& r : rows) {
      if (!s.ok()) break;
      uint8_t point[kPointBytes];
      EncodePoint(&r, point);
      const off_t at =
          data_offset_ +
          static_cast<off_t>(r.frame - first_frame_) * static_cast<off_t>(frame_bytes) +
          static_cast<off_t>(slot_.at(r.id) * kPointBytes);
      s = WriteAll(fd_, point, kPointBytes, at);
    }
    if (s.ok()) s = WriteHead();
    if (!s.ok() && s.code() == StatusCode::kIoError)
      s = Status::IoError(path_ + ": write failed: " + s.message());
  }
  if (!s.ok()) error_ = s;
  return s;
}

Status C3dStreamWriter::WriteHead() {
  // Data first, then the header that counts it: a reader of a file cut at any moment
  // finds at least the frames its header promises.
  std::vector<std::string> labels, descriptions;
  for (size_t k = 0; k < capacity_; ++k) {
    labels.push_back(k < ids_.size() ? Label(ids_[k]) : "UNUSED" + std::to_string(k + 1));
    descriptions.push_back(k < ids_.size() ? Description(ids_[k]) : "no marker yet");
  }
  const Head head =
      EncodeHead(labels, descriptions, nframes_, frame_rate_hz_, kLabelWidth, kDescriptionWidth);
  return WriteAll(fd_, head.bytes.data(), head.bytes.size(), 0);
}

Status C3dStreamWriter::Finish(const std::vector<TrackRow>& all_rows) {
  if (fd_ >= 0) ::close(fd_);
  fd_ = -1;
  if (!error_.ok()) return error_;
  // The final file holds exactly the markers seen, padded to whole blocks.
  return WriteC3d(path_, all_rows, frame_rate_hz_);
}

namespace {

struct Reader {
  const std::vector<uint8_t>& b;
  // Overflow-safe: offsets come from the file.
  bool Has(size_t at, size_t n) const { return at <= b.size() && n <= b.size() - at; }
  int16_t I16(size_t at) const { return static_cast<int16_t>(b[at] | (b[at + 1] << 8)); }
  uint16_t U16(size_t at) const { return static_cast<uint16_t>(b[at] | (b[at + 1] << 8)); }
  float F32(size_t at) const {
    uint32_t u = b[at] | (b[at + 1] << 8) | (b[at + 2] << 16) | (uint32_t(b[at + 3]) << 24);
    float f;
    std::memcpy(&f, &u, 4);
    return f;
  }
};

struct Param {
  int8_t type = 0;
  std::vector<int> dims;
  size_t data_at = 0;
};

// A file of a few GB is not a marker recording; the bound keeps a hostile file from
// making the reader allocate without end.
constexpr size_t kMaxC3dFileBytes = size_t{4} << 30;

}  // namespace

Result<C3dContents> ReadC3d(const std::string& path) {
  if (Status s = CheckInputFile(path); !s.ok()) return s;
  std::ifstream in(path, std::ios::binary);
  if (!in) return Status::NotFound(path + ": cannot be opened");
  in.seekg(0, std::ios::end);
  const std::streamoff size = in.tellg();
  if (size < 0 || static_cast<size_t>(size) > kMaxC3dFileBytes)
    return Status::InvalidArgument(path + ": not a C3D file of this size");
  in.seekg(0);
  std::vector<uint8_t> bytes(static_cast<size_t>(size));
  in.read(reinterpret_cast<char*>(bytes.data()), size);
  if (in.gcount() != size) return Status::IoError(path + ": read failed");
  Reader r{bytes};
  if (!r.Has(0, kBlock) || bytes[1] != 0x50)
    return Status::InvalidArgument(path + ": not a C3D file");
  const int param_block = bytes[0];
  if (param_block < 1) return Status::InvalidArgument(path + ": bad header (parameter block 0)");
  const size_t pstart = static_cast<size_t>(param_block - 1) * kBlock;
  if (!r.Has(pstart, 4) || bytes[pstart + 3] != kIntelProcessor) {
    return Status::InvalidArgument(path + ": only Intel byte order is supported");
  }
  C3dContents c;
  const int npoints = r.I16(2);
  const int analog_per_frame = r.I16(4);
  c.first_frame = r.U16(6);
  int64_t last_frame = r.U16(8);
  const float scale = r.F32(12);
  const int data_block = r.U16(16);
  c.frame_rate_hz = r.F32(20);
  if (npoints < 0 || analog_per_frame < 0 || data_block < 1 || last_frame < c.first_frame - 1 ||
      !std::isfinite(scale) || !std::isfinite(c.frame_rate_hz)) {
    return Status::InvalidArgument(path + ": bad header");
  }

  // Walk the parameters.
  std::map<int, std::string> group_names;
  std::map<std::string, Param> params;  // GROUP:NAME
  size_t at = pstart + 4;
  const size_t pend = pstart + static_cast<size_t>(bytes[pstart + 2]) * kBlock;
  while (r.Has(at, 4) && at < pend) {
    const int8_t nlen = static_cast<int8_t>(bytes[at]);
    const int8_t gid = static_cast<int8_t>(bytes[at + 1]);
    const int len = std::abs(nlen);
    if (len == 0 || gid == 0) break;
    if (!r.Has(at + 2, len + 2)) break;
    const std::string name(bytes.begin() + at + 2, bytes.begin() + at + 2 + len);
    const size_t off_at = at + 2 + len;
    const int16_t offset = r.I16(off_at);
    if (gid < 0) {
      group_names[-gid] = name;
    } else if (r.Has(off_at + 2, 2)) {
      Param p;
      p.type = static_cast<int8_t>(bytes[off_at + 2]);
      const int ndims = bytes[off_at + 3];
      if (r.Has(off_at + 4, ndims)) {
        for (int k = 0; k < ndims; ++k) p.dims.push_back(bytes[off_at + 4 + k]);
        p.data_at = off_at + 4 + ndims;
        params[group_names[gid] + ":" + name] = p;
      }
    }
    if (offset <= 0) break;
    at = off_at + offset;
  }
  // LABELS, then LABELS2, LABELS3, ... (a dimension holds at most 255 strings).
  for (int part = 1;; ++part) {
    auto it = params.find(part == 1 ? "POINT:LABELS" : "POINT:LABELS" + std::to_string(part));
    if (it == params.end()) break;
    const Param& p = it->second;
    if (p.type != -1 || p.dims.size() != 2) break;
    const int width = p.dims[0], count = p.dims[1];
    size_t q = p.data_at;
    for (int k = 0; k < count && r.Has(q, width); ++k, q += width) {
      std::string s(bytes.begin() + q, bytes.begin() + q + width);
      s.erase(s.find_last_not_of(' ') + 1);
      c.labels.push_back(s);
    }
  }
  // Beyond 65535 frames the header says 65535 and TRIAL:ACTUAL_END_FIELD the count.
  if (last_frame == 65535) {
    auto it = params.find("TRIAL:ACTUAL_END_FIELD");
    if (it != params.end() && it->second.type == 2 && it->second.dims == std::vector<int>{2} &&
        r.Has(it->second.data_at, 4)) {
      last_frame =
          int64_t{r.U16(it->second.data_at)} | (int64_t{r.U16(it->second.data_at + 2)} << 16);
    }
  }

  const bool is_float = scale < 0;
  const size_t word = is_float ? 4 : 2;
  const size_t frame_bytes = (static_cast<size_t>(npoints) * 4 + analog_per_frame) * word;
  size_t p = static_cast<size_t>(data_block - 1) * kBlock;
  if (frame_bytes == 0) return c;  // nothing to read, however many frames
  for (int64_t f = c.first_frame; f <= last_frame; ++f, p += frame_bytes) {
    if (!r.Has(p, frame_bytes)) {
      return Status::InvalidArgument(path + ": data section truncated at frame " +
                                     std::to_string(f - c.first_frame) + " of " +
                                     std::to_string(last_frame - c.first_frame + 1));
    }
    for (int k = 0; k < npoints; ++k) {
      const size_t q = p + static_cast<size_t>(k) * 4 * word;
      double x, y, z, w;
      if (is_float) {
        x = r.F32(q), y = r.F32(q + 4), z = r.F32(q + 8), w = r.F32(q + 12);
      } else {
        x = r.I16(q) * scale, y = r.I16(q + 2) * scale, z = r.I16(q + 4) * scale, w = r.I16(q + 6);
      }
      if (!(w >= 0)) continue;  // not seen (negative), or not a number
      TrackRow row;
      row.frame = f - c.first_frame;
      row.time_s = c.frame_rate_hz > 0 ? row.frame / c.frame_rate_hz : 0;
      row.id = k;
      row.p_mm = Eigen::Vector3d(x, y, z);
      const int iw = w < 65536 ? static_cast<int>(w) : 0xffff;
      row.residual_px = (iw & 0xff) / 10.0;
      row.n_cameras = __builtin_popcount((iw >> 8) & 0xff);
      c.rows.push_back(row);
    }
  }
  return c;
}

}  // namespace ocelli
