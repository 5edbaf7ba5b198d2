#include "tptio/data/bag_check.h"

#include <algorithm>
#include <cstdint>
#include <cstring>
#include <fstream>
#include <map>
#include <set>
#include <string>
#include <vector>

#include "tptio/core/error.h"

#ifdef TPTIO_HAVE_ROSBAG
#include <bzlib.h>
#include <roslz4/lz4s.h>
#include <sensor_msgs/CompressedImage.h>
#include <sensor_msgs/Image.h>
#include <sensor_msgs/Imu.h>
#endif

namespace tptio {

#ifndef TPTIO_HAVE_ROSBAG

void checkBagStructure(const std::string& path) {
  throw InputError(path + ": built without ROS bag support");
}

std::string messageLengthProblem(const std::string&, const std::string&, const std::uint8_t*, std::size_t) {
  return "built without ROS bag support";
}

#else

namespace {

// Record op codes and limits of the bag format 2.0 (rosbag/constants.h).
constexpr std::uint8_t kOpMsgData = 0x02, kOpFileHeader = 0x03, kOpIndexData = 0x04, kOpChunk = 0x05,
                       kOpChunkInfo = 0x06, kOpConnection = 0x07;
constexpr std::uint32_t kMaxHeaderBytes = 16u << 20;  // real record headers are a few KB
constexpr std::uint32_t kMaxChunkBytes = 1u << 30;    // real chunks are ~768 KB (one large image at most)
constexpr std::size_t kImuPayloadBytes = 37 * 8;      // orientation, 3 vectors, 3 covariances (float64)

using Fields = std::map<std::string, std::string>;

std::uint32_t u32At(const char* p) {
  std::uint32_t v = 0;
  std::memcpy(&v, p, 4);  // the bag format is little-endian, as every host tptio supports
  return v;
}

/// One record: "u32 header_len, header fields, u32 data_len, data" at `pos` (file or chunk offset).
struct Record {
  std::uint64_t pos = 0;
  std::uint8_t op = 0;
  Fields fields;
  std::uint64_t data_pos = 0;
  std::uint32_t data_len = 0;
};

/// Fields "u32 len, name=value" of a header; "" on success, else what is wrong.
std::string parseFields(const char* p, std::size_t n, Fields& out) {
  while (n > 0) {
    if (n < 4) return "header field length cut short";
    const std::uint32_t len = u32At(p);
    p += 4, n -= 4;
    if (len > n) return "header field of " + std::to_string(len) + " bytes runs past its header";
    const char* eq = static_cast<const char*>(std::memchr(p, '=', len));
    if (!eq) return "header field without '='";
    out[std::string(p, eq)] = std::string(eq + 1, p + len);
    p += len, n -= len;
  }
  return "";
}

template <typename T>
bool fieldAs(const Fields& f, const std::string& name, T* v) {
  const auto it = f.find(name);
  if (it == f.end() || it->second.size() != sizeof(T)) return false;
  std::memcpy(v, it->second.data(), sizeof(T));
  return true;
}

class Checker {
 public:
  explicit Checker(const std::string& path) : path_(path) {}

  void run() {
    std::ifstream in(path_, std::ios::binary);
    if (!in) throw InputError(path_ + ": cannot open bag file");
    in.seekg(0, std::ios::end);
    size_ = static_cast<std::uint64_t>(in.tellg());
    in.seekg(0);
    checkVersion(in);
    readTopLevel(in);
    checkIndex(in);
  }

 private:
  [[noreturn]] void fail(std::uint64_t pos, const std::string& what) const {
    throw InputError(path_ + ": not a readable ROS1 bag: byte " + std::to_string(pos) + ": " + what +
                     " (corrupt or truncated)");
  }

  void checkVersion(std::ifstream& in) {
    char line[13] = {};
    in.read(line, sizeof line);
    const std::string got(line, static_cast<std::size_t>(in.gcount()));
    if (got == "#ROSBAG V2.0\n") return;
    if (got.compare(0, 9, "#ROSBAG V") == 0)
      throw InputError(path_ + ": not a readable ROS1 bag: format " + got.substr(9, got.find('\n') - 9) +
                       " is not supported (only 2.0, what rosbag has written since 2010)");
    throw InputError(path_ + ": not a readable ROS1 bag: no '#ROSBAG V2.0' line at the start");
  }

  // Reads one record header at `pos` of a buffer or the file; `avail` bytes from pos are valid.
  Record parseRecord(const char* p, std::uint64_t pos, std::uint64_t avail, std::uint64_t report_base) const {
    Record r;
    r.pos = pos;
    if (avail < 4) fail(report_base + pos, "record cut short (no header length)");
    const std::uint32_t header_len = u32At(p);
    if (header_len > avail - 4 || header_len > kMaxHeaderBytes)
      fail(report_base + pos, "record header of " + std::to_string(header_len) + " bytes runs past the end");
    const std::string why = parseFields(p + 4, header_len, r.fields);
    if (!why.empty()) fail(report_base + pos, why);
    if (!fieldAs(r.fields, "op", &r.op)) fail(report_base + pos, "record without an op field");
    const std::uint64_t after_header = 4 + static_cast<std::uint64_t>(header_len);
    if (avail - after_header < 4) fail(report_base + pos, "record cut short (no data length)");
    r.data_len = u32At(p + after_header);
    r.data_pos = pos + after_header + 4;
    if (r.data_len > avail - after_header - 4)
      fail(report_base + pos, "record data of " + std::to_string(r.data_len) + " bytes runs past the end");
    return r;
  }

  std::string readAt(std::ifstream& in, std::uint64_t pos, std::uint64_t n) const {
    std::string buf(n, '\0');
    in.clear();
    in.seekg(static_cast<std::streamoff>(pos));
    in.read(buf.data(), static_cast<std::streamsize>(n));
    if (static_cast<std::uint64_t>(in.gcount()) != n) fail(pos, "read error");
    return buf;
  }

  // Every top-level record, in file order.
  void readTopLevel(std::ifstream& in) {
    std::uint64_t pos = 13;
    while (pos < size_) {
      const std::uint64_t avail = size_ - pos;
      // Header length and header first, then the data length behind it.
      const std::string len = readAt(in, pos, std::min<std::uint64_t>(avail, 4));
      if (len.size() < 4) fail(pos, "record cut short (no header length)");
      const std::uint32_t header_len = u32At(len.data());
      if (header_len > kMaxHeaderBytes || header_len > avail - 4)
        fail(pos, "record header of " + std::to_string(header_len) + " bytes runs past the end of the file");
      const std::uint64_t head_bytes = std::min<std::uint64_t>(avail, 4 + static_cast<std::uint64_t>(header_len) + 4);
      const std::string head = readAt(in, pos, head_bytes);
      Record r = parseRecord(head.data(), 0, avail, pos);
      r.pos = pos;
      r.data_pos += pos;
      index_[pos] = records_.size();
      records_.push_back(std::move(r));
      pos = records_.back().data_pos + records_.back().data_len;
    }
  }

  const Record& recordAt(std::uint64_t pos, std::uint8_t op, const char* what, std::uint64_t from) const {
    const auto it = index_.find(pos);
    if (it == index_.end() || records_[it->second].op != op)
      fail(from, std::string(what) + " position " + std::to_string(pos) + " is not the start of such a record");
    return records_[it->second];
  }

  void checkIndex(std::ifstream& in) {
    if (records_.empty() || records_[0].op != kOpFileHeader) fail(13, "the first record is not the bag header");
    const Record& header = records_[0];
    if (header.fields.count("encryptor")) fail(header.pos, "encrypted bags are not supported");
    std::uint64_t index_pos = 0;
    std::uint32_t conn_count = 0, chunk_count = 0;
    if (!fieldAs(header.fields, "index_pos", &index_pos) || !fieldAs(header.fields, "conn_count", &conn_count) ||
        !fieldAs(header.fields, "chunk_count", &chunk_count))
      fail(header.pos, "bag header without index_pos, conn_count and chunk_count");
    if (index_pos == 0)
      throw InputError(path_ + ": not a readable ROS1 bag: it has no index (recording interrupted? "
                               "`rosbag reindex` repairs it)");
    const auto first = index_.find(index_pos);
    if (first == index_.end()) fail(header.pos, "index_pos " + std::to_string(index_pos) + " is not a record");
    const std::size_t k0 = first->second;
    if (static_cast<std::uint64_t>(k0) + conn_count + chunk_count > records_.size())
      fail(index_pos, std::to_string(conn_count) + " connections and " + std::to_string(chunk_count) +
                          " chunk infos announced, fewer records follow");

    for (std::size_t k = k0; k < k0 + conn_count; ++k) readConnection(in, records_[k]);
    for (std::size_t k = k0 + conn_count; k < k0 + conn_count + chunk_count; ++k) checkChunkInfo(in, records_[k]);
  }

  void readConnection(std::ifstream& in, const Record& r) {
    if (r.op != kOpConnection) fail(r.pos, "expected a connection record");
    std::uint32_t id = 0;
    if (!fieldAs(r.fields, "conn", &id) || !r.fields.count("topic")) fail(r.pos, "connection without conn/topic");
    // The data is the connection header: "u32 len" + fields, as rosbag reads it.
    const std::string data = readAt(in, r.data_pos - 4, 4 + static_cast<std::uint64_t>(r.data_len));
    Fields f;
    const std::string why = parseFields(data.data() + 4, r.data_len, f);
    if (!why.empty()) fail(r.pos, "connection header: " + why);
    connections_[id] = {f["type"], f["md5sum"]};
  }

  void checkChunkInfo(std::ifstream& in, const Record& r) {
    if (r.op != kOpChunkInfo) fail(r.pos, "expected a chunk info record");
    std::uint64_t chunk_pos = 0;
    std::uint32_t count = 0;
    if (!fieldAs(r.fields, "chunk_pos", &chunk_pos) || !fieldAs(r.fields, "count", &count))
      fail(r.pos, "chunk info without chunk_pos/count");
    if (static_cast<std::uint64_t>(count) * 8 != r.data_len)
      fail(r.pos, "chunk info announces " + std::to_string(count) + " connections in " + std::to_string(r.data_len) +
                      " bytes");
    const std::string data = readAt(in, r.data_pos, r.data_len);
    std::set<std::uint32_t> conns;
    for (std::uint32_t i = 0; i < count; ++i) conns.insert(u32At(data.data() + 8 * i));

    const Record& chunk = recordAt(chunk_pos, kOpChunk, "chunk", r.pos);
    const std::string content = decompress(in, chunk);
    const std::map<std::uint64_t, Record> inner = chunkRecords(content);
    // rosbag reads one index record per connection of the chunk, right after the chunk.
    const std::size_t c = index_.at(chunk.pos);
    for (std::size_t k = c + 1; k <= c + conns.size(); ++k) {
      if (k >= records_.size())
        fail(chunk.pos, "chunk without its " + std::to_string(conns.size()) + " index records");
      checkIndexRecord(in, records_[k], inner, chunk);
    }
  }

  std::string decompress(std::ifstream& in, const Record& chunk) const {
    std::uint32_t size = 0;
    const auto comp = chunk.fields.find("compression");
    if (comp == chunk.fields.end() || !fieldAs(chunk.fields, "size", &size))
      fail(chunk.pos, "chunk without compression/size");
    if (size > kMaxChunkBytes) fail(chunk.pos, "chunk of " + std::to_string(size) + " bytes (more than 1 GiB)");
    std::string data = readAt(in, chunk.data_pos, chunk.data_len);
    if (comp->second == "none") {
      if (size != chunk.data_len) fail(chunk.pos, "uncompressed chunk size differs from its data length");
      return data;
    }
    std::string out(size, '\0');
    unsigned int out_size = size;
    bool ok = false;
    if (comp->second == "lz4") {
      ok = roslz4_buffToBuffDecompress(data.data(), chunk.data_len, out.data(), &out_size) == ROSLZ4_OK;
    } else if (comp->second == "bz2") {
      ok = BZ2_bzBuffToBuffDecompress(out.data(), &out_size, data.data(), chunk.data_len, 0, 0) == BZ_OK;
    } else {
      fail(chunk.pos, "unknown chunk compression '" + comp->second + "'");
    }
    if (!ok || out_size != size) fail(chunk.pos, comp->second + " chunk does not decompress to its stated size");
    return out;
  }

  // The records inside a (decompressed) chunk, by offset.
  std::map<std::uint64_t, Record> chunkRecords(const std::string& content) const {
    std::map<std::uint64_t, Record> out;
    std::uint64_t pos = 0;
    while (pos < content.size()) {
      Record r = parseRecord(content.data() + pos, pos, content.size() - pos, 0);
      const std::uint64_t next = r.data_pos + r.data_len;
      out.emplace(pos, std::move(r));
      pos = next;
    }
    return out;
  }

  void checkIndexRecord(std::ifstream& in, const Record& r, const std::map<std::uint64_t, Record>& inner,
                        const Record& chunk) const {
    if (r.op != kOpIndexData) fail(r.pos, "expected an index record after the chunk at byte " + std::to_string(chunk.pos));
    std::uint32_t ver = 0, conn = 0, count = 0;
    if (!fieldAs(r.fields, "ver", &ver) || !fieldAs(r.fields, "conn", &conn) || !fieldAs(r.fields, "count", &count))
      fail(r.pos, "index record without ver/conn/count");
    if (ver != 1) fail(r.pos, "index record version " + std::to_string(ver) + " (expected 1)");
    const auto c = connections_.find(conn);
    if (c == connections_.end()) fail(r.pos, "index names connection " + std::to_string(conn) + ", which the bag does not define");
    if (static_cast<std::uint64_t>(count) * 12 != r.data_len)
      fail(r.pos, "index announces " + std::to_string(count) + " entries in " + std::to_string(r.data_len) + " bytes");
    const std::string entries = readAt(in, r.data_pos, r.data_len);
    for (std::uint32_t i = 0; i < count; ++i) {
      const std::uint32_t offset = u32At(entries.data() + 12 * i + 8);
      const auto m = inner.find(offset);
      if (m == inner.end() || m->second.op != kOpMsgData)
        fail(r.pos, "index entry " + std::to_string(i) + " points at chunk offset " + std::to_string(offset) +
                        ", which is not a message of the chunk at byte " + std::to_string(chunk.pos));
    }
  }

  struct Connection {
    std::string type, md5;
  };
  std::string path_;
  std::uint64_t size_ = 0;
  std::vector<Record> records_;
  std::map<std::uint64_t, std::size_t> index_;  // file position -> records_
  std::map<std::uint32_t, Connection> connections_;
};

}  // namespace

std::string messageLengthProblem(const std::string& datatype, const std::string& md5, const std::uint8_t* data,
                                 std::size_t size) {
  const char* p = reinterpret_cast<const char*>(data);
  std::size_t n = size;
  auto skip = [&](std::size_t k) {
    if (n < k) return false;
    p += k, n -= k;
    return true;
  };
  auto sized = [&]() {  // a string or uint8[]: u32 length + bytes
    if (n < 4) return false;
    const std::uint32_t len = u32At(p);
    return skip(4) && skip(len);
  };
  auto header = [&]() { return skip(12) && sized(); };  // seq, stamp, frame_id
  namespace mt = ros::message_traits;
  bool ok = true;
  if (datatype == mt::DataType<sensor_msgs::Image>::value() && md5 == mt::MD5Sum<sensor_msgs::Image>::value())
    ok = header() && skip(8) && sized() && skip(5) && sized();  // h, w, encoding, is_bigendian, step, data
  else if (datatype == mt::DataType<sensor_msgs::CompressedImage>::value() &&
           md5 == mt::MD5Sum<sensor_msgs::CompressedImage>::value())
    ok = header() && sized() && sized();  // format, data
  else if (datatype == mt::DataType<sensor_msgs::Imu>::value() && md5 == mt::MD5Sum<sensor_msgs::Imu>::value())
    ok = header() && skip(kImuPayloadBytes);
  return ok ? "" : "a length field runs past the end of the " + std::to_string(size) + "-byte message";
}

void checkBagStructure(const std::string& path) { Checker(path).run(); }

#endif  // TPTIO_HAVE_ROSBAG

}  // namespace tptio
