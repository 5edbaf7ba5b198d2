#pragma once
// Minimal streaming JSON writer (no dependency): objects, arrays, numbers, strings, bools.
// Non-finite numbers are written as null (JSON has no NaN/inf). Commas and indentation are
// handled here so callers only say what they write.
#include <cstdint>
#include <string>
#include <vector>

namespace tptio::results {

class JsonWriter {
 public:
  explicit JsonWriter(int indent = 2) : indent_(indent) {}

  JsonWriter& beginObject();
  JsonWriter& endObject();
  JsonWriter& beginArray();
  JsonWriter& endArray();
  /// Key of the next value inside an object.
  JsonWriter& key(const std::string& k);
  JsonWriter& value(double v);
  JsonWriter& value(std::int64_t v);
  JsonWriter& value(std::size_t v) { return value(static_cast<std::int64_t>(v)); }
  JsonWriter& value(int v) { return value(static_cast<std::int64_t>(v)); }
  JsonWriter& value(bool v);
  JsonWriter& value(const std::string& v);
  JsonWriter& value(const char* v) { return value(std::string(v)); }
  JsonWriter& null();
  /// A flat array of numbers on one line.
  JsonWriter& numbers(const std::vector<double>& v);

  template <typename T>
  JsonWriter& field(const std::string& k, const T& v) {
    key(k);
    return value(v);
  }

  const std::string& str() const { return out_; }
  /// JSON string literal with escapes.
  static std::string quote(const std::string& s);
  /// Shortest round-trip-safe text of a double ("null" when not finite).
  static std::string number(double v);

 private:
  void beforeValue();
  void newline();
  void close(char bracket);
  std::string out_;
  std::vector<bool> first_;  ///< per open container: nothing written in it yet
  bool after_key_ = false;
  int indent_;
};

}  // namespace tptio::results
