#include "ocelli/io/c3d.h"

// GCC 12 reports a false -Wrestrict inside std::string concatenation at -O3 (GCC bug 105329).
#pragma GCC diagnostic ignored "-Wrestrict"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <fstream>
#include <map>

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
               const std::string& desc) {
    size_t width = 1;
    for (const auto& s : strings) width = std::max(width, s.size());
    Begin(static_cast<int8_t>(group), name);
    buf_->I8(-1);
    buf_->U8(2);
    buf_->U8(static_cast<uint8_t>(width));
    buf_->U8(static_cast<uint8_t>(strings.size()));
    for (const auto& s : strings) {
      std::string p = s;
      p.resize(width, ' ');
      buf_->Str(p);
    }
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

}  // namespace

Status WriteC3d(const std::string& path, const std::vector<TrackRow>& rows, double frame_rate_hz) {
  if (!(frame_rate_hz > 0)) return Status::InvalidArgument(path + ": frame rate must be positive");
  std::vector<int64_t> ids;
  std::map<int64_t, std::map<int64_t, const TrackRow*>> by_frame;
  for (const TrackRow& r : rows) {
    if (std::find(ids.begin(), ids.end(), r.id) == ids.end()) ids.push_back(r.id);
    by_frame[r.frame][r.id] = &r;
  }
  const int64_t first = by_frame.empty() ? 0 : by_frame.begin()->first;
  const int64_t last = by_frame.empty() ? 0 : by_frame.rbegin()->first;
  const int64_t nframes = by_frame.empty() ? 0 : last - first + 1;
  if (ids.size() > 32767 || nframes > 32767 * 2) {
    return Status::InvalidArgument(path + ": too many markers or frames for C3D");
  }

  std::vector<std::string> labels, descriptions;
  for (int64_t id : ids) {
    labels.push_back("M" + std::to_string(id));
    descriptions.push_back("ocelli marker " + std::to_string(id));
  }

  // Parameters first (their size sets the data start block).
  Buffer params;
  params.U8(1);
  params.U8(0x50);
  params.U8(0);  // number of parameter blocks, patched below
  params.U8(kIntelProcessor);
  ParameterWriter pw(&params);
  pw.Group(1, "POINT", "3-D point parameters");
  pw.Int16(1, "USED", static_cast<int16_t>(ids.size()), "number of points");
  // FRAMES is a signed 16-bit field; files with more frames store it as unsigned, which
  // readers accept (the header's last-frame word is authoritative for them too).
  pw.Int16(1, "FRAMES", static_cast<int16_t>(static_cast<uint16_t>(nframes)), "number of frames");
  pw.Float(1, "SCALE", -1.0f, "negative: float data");
  pw.Float(1, "RATE", static_cast<float>(frame_rate_hz), "frame rate, Hz");
  const size_t data_start_at_param = params.size();
  pw.Int16(1, "DATA_START", 0, "first block of the data section");
  pw.String(1, "UNITS", "mm", "units of the 3-D data");
  pw.Strings(1, "LABELS", labels, "marker labels");
  pw.Strings(1, "DESCRIPTIONS", descriptions, "marker descriptions");
  pw.Group(2, "ANALOG", "analog parameters");
  pw.Int16(2, "USED", 0, "number of analog channels");
  pw.Float(2, "RATE", 0.0f, "analog rate");
  pw.Group(3, "MANUFACTURER", "who wrote the file");
  pw.String(3, "COMPANY", "ocelli", "");
  pw.String(3, "SOFTWARE", "ocelli 0.1.0", "");
  pw.Finish();
  const int param_blocks = static_cast<int>((params.size() + kBlock - 1) / kBlock);
  params.PadTo(static_cast<size_t>(param_blocks) * kBlock);
  params.bytes()[2] = static_cast<uint8_t>(param_blocks);
  const int data_start_block = 2 + param_blocks;  // blocks are numbered from 1
  // DATA_START's value sits after: name len(1) id(1) name(10) offset(2) type(1) dims(1).
  params.PatchI16(data_start_at_param + 2 + 10 + 2 + 2, static_cast<int16_t>(data_start_block));

  Buffer header;
  header.U8(2);
  header.U8(0x50);
  header.I16(static_cast<int16_t>(ids.size()));
  header.I16(0);  // analog measurements per frame
  header.I16(1);  // first frame
  header.I16(static_cast<int16_t>(static_cast<uint16_t>(nframes)));  // last frame
  header.I16(10);                                                    // max interpolation gap
  header.F32(-1.0f);                                                 // scale: float data
  header.I16(static_cast<int16_t>(data_start_block));
  header.I16(0);  // analog samples per frame
  header.F32(static_cast<float>(frame_rate_hz));
  header.PadTo(kBlock);

  Buffer data;
  for (int64_t f = first; f < first + nframes; ++f) {
    const auto it = by_frame.find(f);
    for (int64_t id : ids) {
      const TrackRow* r = nullptr;
      if (it != by_frame.end()) {
        const auto jt = it->second.find(id);
        if (jt != it->second.end()) r = jt->second;
      }
      if (r) {
        data.F32(static_cast<float>(r->p_mm.x()));
        data.F32(static_cast<float>(r->p_mm.y()));
        data.F32(static_cast<float>(r->p_mm.z()));
        const int residual = std::clamp(static_cast<int>(std::lround(r->residual_px * 10)), 0, 255);
        const int mask = r->n_cameras >= 8 ? 0xff : ((1 << std::max(0, r->n_cameras)) - 1);
        data.F32(static_cast<float>((mask << 8) | residual));
      } else {
        data.F32(0);
        data.F32(0);
        data.F32(0);
        data.F32(-1.0f);
      }
    }
  }
  data.PadTo(((data.size() + kBlock - 1) / kBlock) * kBlock);

  std::ofstream out(path, std::ios::binary);
  if (!out) return Status::IoError(path + ": cannot be opened for writing");
  for (Buffer* b : {&header, &params, &data}) {
    out.write(reinterpret_cast<const char*>(b->bytes().data()),
              static_cast<std::streamsize>(b->size()));
  }
  out.flush();
  if (!out) return Status::IoError(path + ": write failed (disk full?)");
  return Status::Ok();
}

namespace {

struct Reader {
  const std::vector<uint8_t>& b;
  bool Has(size_t at, size_t n) const { return at + n <= b.size(); }
  int16_t I16(size_t at) const { return static_cast<int16_t>(b[at] | (b[at + 1] << 8)); }
  uint16_t U16(size_t at) const { return static_cast<uint16_t>(b[at] | (b[at + 1] << 8)); }
  float F32(size_t at) const {
    uint32_t u = b[at] | (b[at + 1] << 8) | (b[at + 2] << 16) | (uint32_t(b[at + 3]) << 24);
    float f;
    std::memcpy(&f, &u, 4);
    return f;
  }
};

}  // namespace

Result<C3dContents> ReadC3d(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return Status::NotFound(path + ": cannot be opened");
  std::vector<uint8_t> bytes((std::istreambuf_iterator<char>(in)),
                             std::istreambuf_iterator<char>());
  Reader r{bytes};
  if (!r.Has(0, kBlock) || bytes[1] != 0x50)
    return Status::InvalidArgument(path + ": not a C3D file");
  const int param_block = bytes[0];
  const size_t pstart = static_cast<size_t>(param_block - 1) * kBlock;
  if (!r.Has(pstart, 4) || bytes[pstart + 3] != kIntelProcessor) {
    return Status::InvalidArgument(path + ": only Intel byte order is supported");
  }
  C3dContents c;
  const int npoints = r.I16(2);
  const int analog_per_frame = r.I16(4);
  c.first_frame = r.U16(6);
  const int last_frame = r.U16(8);
  const float scale = r.F32(12);
  const int data_block = r.U16(16);
  c.frame_rate_hz = r.F32(20);
  if (npoints < 0 || last_frame < c.first_frame - 1) {
    return Status::InvalidArgument(path + ": bad header");
  }

  // Walk the parameters for POINT:LABELS.
  std::map<int, std::string> group_names;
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
    } else if (group_names[gid] == "POINT" && name == "LABELS" && r.Has(off_at + 2, 2)) {
      const int8_t type = static_cast<int8_t>(bytes[off_at + 2]);
      const int ndims = bytes[off_at + 3];
      if (type == -1 && ndims == 2 && r.Has(off_at + 4, 2)) {
        const int width = bytes[off_at + 4], count = bytes[off_at + 5];
        size_t p = off_at + 6;
        for (int k = 0; k < count && r.Has(p, width); ++k, p += width) {
          std::string s(bytes.begin() + p, bytes.begin() + p + width);
          s.erase(s.find_last_not_of(' ') + 1);
          c.labels.push_back(s);
        }
      }
    }
    if (offset == 0) break;
    at = off_at + offset;
  }

  const bool is_float = scale < 0;
  const size_t word = is_float ? 4 : 2;
  const size_t frame_bytes = (static_cast<size_t>(npoints) * 4 + analog_per_frame) * word;
  size_t p = static_cast<size_t>(data_block - 1) * kBlock;
  for (int f = c.first_frame; f <= last_frame; ++f, p += frame_bytes) {
    if (!r.Has(p, frame_bytes)) return Status::InvalidArgument(path + ": data section truncated");
    for (int k = 0; k < npoints; ++k) {
      const size_t q = p + static_cast<size_t>(k) * 4 * word;
      double x, y, z, w;
      if (is_float) {
        x = r.F32(q), y = r.F32(q + 4), z = r.F32(q + 8), w = r.F32(q + 12);
      } else {
        x = r.I16(q) * scale, y = r.I16(q + 2) * scale, z = r.I16(q + 4) * scale, w = r.I16(q + 6);
      }
      if (w < 0) continue;
      TrackRow row;
      row.frame = f - c.first_frame;
      row.time_s = c.frame_rate_hz > 0 ? row.frame / c.frame_rate_hz : 0;
      row.id = k;
      row.p_mm = Eigen::Vector3d(x, y, z);
      const int iw = static_cast<int>(w);
      row.residual_px = (iw & 0xff) / 10.0;
      row.n_cameras = __builtin_popcount((iw >> 8) & 0xff);
      c.rows.push_back(row);
    }
  }
  return c;
}

}  // namespace ocelli
