#pragma once
/// @file safetensors.hpp
/// A strict reader and a writer for the safetensors format (huggingface/safetensors), the file format of the
/// neural descriptor field's weights and test vectors.
///
/// Layout: bytes [0, 8) = N, a little-endian uint64; bytes [8, 8 + N) = a UTF-8 JSON object
/// { "name": {"dtype": "F32", "shape": [d0, d1, ...], "data_offsets": [begin, end]}, ..., "__metadata__": {str: str} }
/// (padded with trailing spaces); bytes [8 + N, size) = the data buffer, tensors row-major little-endian, where
/// each tensor occupies buffer[begin, end) and end - begin = dtype_size * prod(shape).
///
/// Validation (every violation throws nodtamp::FileError naming the file and the problem, never crashes; the
/// reader is fuzzed, tests/fuzz/safetensors_fuzz.cpp): the file holds at least the 8-byte length; N fits in the
/// file and is at most 100 MB; the header is one JSON object (strict grammar, no duplicate keys, nesting depth
/// limited); every entry has exactly dtype, shape and data_offsets; the dtype is known; dimensions and offsets are
/// non-negative integers whose products do not overflow; end - begin matches dtype * shape; the tensors, sorted
/// by begin, tile the data buffer exactly (no overlap, no hole, no trailing bytes), as the reference
/// implementation requires.

#include <Eigen/Core>
#include <nodtamp/common.hpp>

#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <map>
#include <set>
#include <span>
#include <string>
#include <string_view>
#include <type_traits>
#include <utility>
#include <vector>

namespace nodtamp::io {

/// Element types of the safetensors format. Conversions to numbers are provided for F32, F64, I64 and I32.
enum class Dtype { kBool, kU8, kI8, kU16, kI16, kF16, kBF16, kU32, kI32, kF32, kU64, kI64, kF64, kF8E4M3, kF8E5M2 };

/// Size of one element in bytes.
inline std::size_t dtype_size(Dtype dtype) {
  switch (dtype) {
    case Dtype::kBool: case Dtype::kU8: case Dtype::kI8: case Dtype::kF8E4M3: case Dtype::kF8E5M2: return 1;
    case Dtype::kU16: case Dtype::kI16: case Dtype::kF16: case Dtype::kBF16: return 2;
    case Dtype::kU32: case Dtype::kI32: case Dtype::kF32: return 4;
    case Dtype::kU64: case Dtype::kI64: case Dtype::kF64: return 8;
  }
  return 1;
}

/// The dtype's name as spelled in the header ("F32").
inline const char* dtype_name(Dtype dtype) {
  switch (dtype) {
    case Dtype::kBool: return "BOOL";
    case Dtype::kU8: return "U8";
    case Dtype::kI8: return "I8";
    case Dtype::kU16: return "U16";
    case Dtype::kI16: return "I16";
    case Dtype::kF16: return "F16";
    case Dtype::kBF16: return "BF16";
    case Dtype::kU32: return "U32";
    case Dtype::kI32: return "I32";
    case Dtype::kF32: return "F32";
    case Dtype::kU64: return "U64";
    case Dtype::kI64: return "I64";
    case Dtype::kF64: return "F64";
    case Dtype::kF8E4M3: return "F8_E4M3";
    case Dtype::kF8E5M2: return "F8_E5M2";
  }
  return "?";
}

/// One tensor's header entry; begin/end are offsets into the data buffer (after the header).
struct TensorInfo {
  std::string name;
  Dtype dtype = Dtype::kF32;
  std::vector<std::int64_t> shape;
  std::size_t begin = 0;
  std::size_t end = 0;
  /// prod(shape) (1 for a scalar, shape []).
  std::size_t element_count() const {
    std::size_t count = 1;
    for (auto d : shape) count *= static_cast<std::size_t>(d);
    return count;
  }
};

/// Formats a shape as "[1000, 3]".
inline std::string shape_string(const std::vector<std::int64_t>& shape) {
  std::string text = "[";
  for (std::size_t i = 0; i < shape.size(); ++i) text += (i ? ", " : "") + std::to_string(shape[i]);
  return text + "]";
}

namespace detail {

/// Largest header accepted, as in the reference implementation (guards against absurd allocations).
inline constexpr std::uint64_t kMaxHeaderBytes = 100'000'000;
/// Nesting depth of JSON accepted; a safetensors header needs 3 (object, entry, shape array).
inline constexpr int kMaxJsonDepth = 8;
/// Longest JSON array accepted (shapes and offset pairs are short; this bounds memory for hostile headers).
inline constexpr std::size_t kMaxJsonArrayLength = 1024;

/// A JSON value of the subset safetensors headers use: objects, arrays, strings, non-negative integers
/// (a header never needs other numbers; true/false/null are accepted and kept as kLiteral so that metadata
/// errors can name them).
struct JsonValue {
  enum class Kind { kObject, kArray, kString, kInteger, kLiteral } kind = Kind::kLiteral;
  std::vector<std::string> keys;                            // kObject: keys, in file order
  std::vector<JsonValue> members;                           // kObject: values, parallel to keys
  std::vector<JsonValue> elements;                          // kArray
  std::string text;                                         // kString, kLiteral
  std::uint64_t integer = 0;                                // kInteger
};

/// Strict recursive-descent JSON parser (RFC 8259 grammar, without fractional or negative numbers).
class JsonParser {
 public:
  JsonParser(std::string_view input, std::string source) : input_(input), source_(std::move(source)) {}

  JsonValue parse_document() {
    skip_whitespace();
    JsonValue value = parse_value(0);
    skip_whitespace();
    if (pos_ != input_.size()) error("unexpected characters after the JSON object");
    return value;
  }

 private:
  [[noreturn]] void error(const std::string& what) const {
    throw FileError("nodtamp: safetensors file '" + source_ + "': header JSON at byte " + std::to_string(pos_) +
                    ": " + what);
  }
  void skip_whitespace() {
    while (pos_ < input_.size() &&
           (input_[pos_] == ' ' || input_[pos_] == '\t' || input_[pos_] == '\n' || input_[pos_] == '\r'))
      ++pos_;
  }
  char peek() const { return pos_ < input_.size() ? input_[pos_] : '\0'; }
  void expect(char c) {
    if (pos_ >= input_.size()) error(std::string("unexpected end, expected '") + c + "'");
    if (input_[pos_] != c) error(std::string("expected '") + c + "'");
    ++pos_;
  }

  JsonValue parse_value(int depth) {
    if (depth >= kMaxJsonDepth) error("nesting deeper than " + std::to_string(kMaxJsonDepth));
    if (pos_ >= input_.size()) error("unexpected end of header");
    const char c = input_[pos_];
    if (c == '{') return parse_object(depth);
    if (c == '[') return parse_array(depth);
    JsonValue value;
    if (c == '"') {
      value.kind = JsonValue::Kind::kString;
      value.text = parse_string();
      return value;
    }
    if (c >= '0' && c <= '9') {
      value.kind = JsonValue::Kind::kInteger;
      value.integer = parse_integer();
      return value;
    }
    for (const char* literal : {"true", "false", "null"}) {
      const std::string_view word(literal);
      if (input_.substr(pos_, word.size()) == word) {
        pos_ += word.size();
        value.kind = JsonValue::Kind::kLiteral;
        value.text = literal;
        return value;
      }
    }
    if (c == '-') error("negative numbers are not valid in a safetensors header");
    error(std::string("unexpected character '") + (c >= 32 && c < 127 ? std::string(1, c) : "?") + "'");
  }

  JsonValue parse_object(int depth) {
    JsonValue value;
    value.kind = JsonValue::Kind::kObject;
    std::set<std::string> keys;
    expect('{');
    skip_whitespace();
    if (peek() == '}') {
      ++pos_;
      return value;
    }
    while (true) {
      skip_whitespace();
      if (peek() != '"') error("expected a string key");
      std::string key = parse_string();
      if (!keys.insert(key).second) error("duplicate key '" + key + "'");
      skip_whitespace();
      expect(':');
      skip_whitespace();
      JsonValue member_value = parse_value(depth + 1);
      value.keys.push_back(std::move(key));
      value.members.push_back(std::move(member_value));
      skip_whitespace();
      if (peek() == ',') {
        ++pos_;
        continue;
      }
      expect('}');
      return value;
    }
  }

  JsonValue parse_array(int depth) {
    JsonValue value;
    value.kind = JsonValue::Kind::kArray;
    expect('[');
    skip_whitespace();
    if (peek() == ']') {
      ++pos_;
      return value;
    }
    while (true) {
      skip_whitespace();
      if (value.elements.size() >= kMaxJsonArrayLength)
        error("array longer than " + std::to_string(kMaxJsonArrayLength) + " elements");
      value.elements.push_back(parse_value(depth + 1));
      skip_whitespace();
      if (peek() == ',') {
        ++pos_;
        continue;
      }
      expect(']');
      return value;
    }
  }

  std::uint64_t parse_integer() {
    if (input_[pos_] == '0' && pos_ + 1 < input_.size() && input_[pos_ + 1] >= '0' && input_[pos_ + 1] <= '9')
      error("leading zeros are not valid JSON");
    std::uint64_t result = 0;
    while (pos_ < input_.size() && input_[pos_] >= '0' && input_[pos_] <= '9') {
      const auto digit = static_cast<std::uint64_t>(input_[pos_] - '0');
      if (result > (std::numeric_limits<std::uint64_t>::max() - digit) / 10) error("integer overflows 64 bits");
      result = result * 10 + digit;
      ++pos_;
    }
    if (pos_ < input_.size() && (input_[pos_] == '.' || input_[pos_] == 'e' || input_[pos_] == 'E'))
      error("only integers are valid in a safetensors header");
    return result;
  }

  unsigned parse_hex4() {
    if (pos_ + 4 > input_.size()) error("truncated \\u escape");
    unsigned code = 0;
    for (int i = 0; i < 4; ++i) {
      const char h = input_[pos_++];
      code <<= 4;
      if (h >= '0' && h <= '9') code |= static_cast<unsigned>(h - '0');
      else if (h >= 'a' && h <= 'f') code |= static_cast<unsigned>(h - 'a' + 10);
      else if (h >= 'A' && h <= 'F') code |= static_cast<unsigned>(h - 'A' + 10);
      else error("bad hex digit in \\u escape");
    }
    return code;
  }

  static void append_utf8(std::string& out, unsigned code) {
    if (code < 0x80) {
      out += static_cast<char>(code);
    } else if (code < 0x800) {
      out += static_cast<char>(0xC0 | (code >> 6));
      out += static_cast<char>(0x80 | (code & 0x3F));
    } else if (code < 0x10000) {
      out += static_cast<char>(0xE0 | (code >> 12));
      out += static_cast<char>(0x80 | ((code >> 6) & 0x3F));
      out += static_cast<char>(0x80 | (code & 0x3F));
    } else {
      out += static_cast<char>(0xF0 | (code >> 18));
      out += static_cast<char>(0x80 | ((code >> 12) & 0x3F));
      out += static_cast<char>(0x80 | ((code >> 6) & 0x3F));
      out += static_cast<char>(0x80 | (code & 0x3F));
    }
  }

  std::string parse_string() {
    expect('"');
    std::string out;
    while (true) {
      if (pos_ >= input_.size()) error("unterminated string");
      const auto c = static_cast<unsigned char>(input_[pos_++]);
      if (c == '"') return out;
      if (c < 0x20) error("control character in string");
      if (c != '\\') {
        out += static_cast<char>(c);
        continue;
      }
      if (pos_ >= input_.size()) error("unterminated escape");
      const char e = input_[pos_++];
      switch (e) {
        case '"': out += '"'; break;
        case '\\': out += '\\'; break;
        case '/': out += '/'; break;
        case 'b': out += '\b'; break;
        case 'f': out += '\f'; break;
        case 'n': out += '\n'; break;
        case 'r': out += '\r'; break;
        case 't': out += '\t'; break;
        case 'u': {
          unsigned code = parse_hex4();
          if (code >= 0xD800 && code < 0xDC00) {
            if (pos_ + 2 > input_.size() || input_[pos_] != '\\' || input_[pos_ + 1] != 'u')
              error("unpaired surrogate in \\u escape");
            pos_ += 2;
            const unsigned low = parse_hex4();
            if (low < 0xDC00 || low >= 0xE000) error("bad low surrogate in \\u escape");
            code = 0x10000 + ((code - 0xD800) << 10) + (low - 0xDC00);
          } else if (code >= 0xDC00 && code < 0xE000) {
            error("unpaired surrogate in \\u escape");
          }
          append_utf8(out, code);
          break;
        }
        default: error("bad escape character");
      }
    }
  }

  std::string_view input_;
  std::string source_;
  std::size_t pos_ = 0;
};

inline bool parse_dtype(std::string_view text, Dtype& dtype) {
  static constexpr std::pair<std::string_view, Dtype> kNames[] = {
      {"BOOL", Dtype::kBool}, {"U8", Dtype::kU8},     {"I8", Dtype::kI8},           {"U16", Dtype::kU16},
      {"I16", Dtype::kI16},   {"F16", Dtype::kF16},   {"BF16", Dtype::kBF16},       {"U32", Dtype::kU32},
      {"I32", Dtype::kI32},   {"F32", Dtype::kF32},   {"U64", Dtype::kU64},         {"I64", Dtype::kI64},
      {"F64", Dtype::kF64},   {"F8_E4M3", Dtype::kF8E4M3}, {"F8_E5M2", Dtype::kF8E5M2}};
  for (const auto& [name, value] : kNames)
    if (name == text) {
      dtype = value;
      return true;
    }
  return false;
}

/// JSON string literal for `text` (escapes quotes, backslashes and control characters).
inline std::string json_quote(std::string_view text) {
  std::string out = "\"";
  for (const char ch : text) {
    const auto c = static_cast<unsigned char>(ch);
    if (c == '"') out += "\\\"";
    else if (c == '\\') out += "\\\\";
    else if (c < 0x20) {
      static constexpr char kHex[] = "0123456789abcdef";
      out += "\\u00";
      out += kHex[c >> 4];
      out += kHex[c & 0xF];
    } else {
      out += ch;
    }
  }
  return out + "\"";
}

template <class T>
constexpr bool kIsSupportedScalar =
    std::is_same_v<T, float> || std::is_same_v<T, double> || std::is_same_v<T, std::int64_t> ||
    std::is_same_v<T, std::int32_t>;

}  // namespace detail

/// A parsed safetensors file held in memory. Immutable after construction.
class SafetensorsFile {
 public:
  /// Reads and validates a file. Throws FileError if it cannot be read or is malformed.
  static SafetensorsFile read(const std::filesystem::path& path) {
    // A directory opens as a stream on Linux and reports a size near 2^63: refuse anything but a regular file.
    std::error_code ec;
    if (std::filesystem::exists(path, ec) && !std::filesystem::is_regular_file(path, ec))
      throw FileError("nodtamp: safetensors file '" + path.string() + "' is " +
                      (std::filesystem::is_directory(path, ec) ? "a directory" : "not a regular file") +
                      ", not a file of weights");
    std::ifstream stream(path, std::ios::binary);
    if (!stream) throw FileError("nodtamp: cannot open safetensors file '" + path.string() + "'");
    stream.seekg(0, std::ios::end);
    const std::streamoff size = stream.tellg();
    if (size < 0) throw FileError("nodtamp: cannot determine the size of '" + path.string() + "'");
    stream.seekg(0, std::ios::beg);
    std::vector<std::byte> bytes(static_cast<std::size_t>(size));
    if (size > 0 && !stream.read(reinterpret_cast<char*>(bytes.data()), size))
      throw FileError("nodtamp: cannot read safetensors file '" + path.string() + "'");
    return parse(std::move(bytes), path.string());
  }

  /// Validates an in-memory file image; `source` names it in error messages.
  static SafetensorsFile parse(std::vector<std::byte> bytes, const std::string& source = "<memory>") {
    SafetensorsFile file;
    file.source_ = source;
    file.bytes_ = std::move(bytes);
    file.validate();
    return file;
  }

  const std::string& source() const { return source_; }
  /// Tensors in the order of their data offsets.
  const std::vector<TensorInfo>& tensors() const { return tensors_; }
  /// The "__metadata__" string map (empty when absent).
  const std::map<std::string, std::string>& metadata() const { return metadata_; }
  bool contains(std::string_view name) const { return find(name) != nullptr; }

  /// The entry of tensor `name`; throws FileError naming it when missing.
  const TensorInfo& info(std::string_view name) const {
    const TensorInfo* found = find(name);
    if (!found) error("missing tensor '" + std::string(name) + "'");
    return *found;
  }

  /// The raw little-endian bytes of tensor `name`.
  std::span<const std::byte> raw(std::string_view name) const {
    const TensorInfo& t = info(name);
    return {bytes_.data() + data_start_ + t.begin, t.end - t.begin};
  }

  /// The values of tensor `name` in row-major order, converted to T (float, double, int64, int32).
  /// Floating-point T accepts F32 and F64 tensors; integer T accepts I64 and I32 (values must fit).
  /// When `expected_shape` is given, the tensor's shape must equal it (FileError otherwise).
  template <class T>
  std::vector<T> values(std::string_view name, const std::vector<std::int64_t>* expected_shape = nullptr) const {
    static_assert(detail::kIsSupportedScalar<T>, "values<T>: T must be float, double, int64_t or int32_t");
    const TensorInfo& t = info(name);
    if (expected_shape && *expected_shape != t.shape)
      error("tensor '" + t.name + "' has shape " + shape_string(t.shape) + ", expected " +
            shape_string(*expected_shape));
    const std::size_t count = t.element_count();
    const std::byte* data = bytes_.data() + data_start_ + t.begin;
    std::vector<T> out(count);
    constexpr bool kFloating = std::is_floating_point_v<T>;
    if (kFloating && t.dtype == Dtype::kF32) {
      copy_convert<float>(data, out);
    } else if (kFloating && t.dtype == Dtype::kF64) {
      copy_convert<double>(data, out);
    } else if (!kFloating && t.dtype == Dtype::kI64) {
      copy_convert_integer<std::int64_t>(data, out, t.name);
    } else if (!kFloating && t.dtype == Dtype::kI32) {
      copy_convert_integer<std::int32_t>(data, out, t.name);
    } else {
      error("tensor '" + t.name + "' has dtype " + dtype_name(t.dtype) + ", expected " +
            (kFloating ? "F32 or F64" : "I64 or I32"));
    }
    return out;
  }

  /// Tensor `name` of shape [rows, cols] (or [rows] when cols < 0 means "a vector") as a row-major-read
  /// Eigen matrix: out(r, c) = tensor[r][c].
  template <class Scalar = float>
  Eigen::Matrix<Scalar, Eigen::Dynamic, Eigen::Dynamic> matrix(std::string_view name, std::int64_t rows,
                                                                 std::int64_t cols) const {
    const std::vector<std::int64_t> shape = cols < 0 ? std::vector<std::int64_t>{rows} : std::vector<std::int64_t>{rows, cols};
    const std::vector<Scalar> data = values<Scalar>(name, &shape);
    const Eigen::Index c = cols < 0 ? 1 : cols;
    Eigen::Matrix<Scalar, Eigen::Dynamic, Eigen::Dynamic> out(rows, c);
    for (Eigen::Index r = 0; r < rows; ++r)
      for (Eigen::Index k = 0; k < c; ++k) out(r, k) = data[static_cast<std::size_t>(r * c + k)];
    return out;
  }

 private:
  [[noreturn]] void error(const std::string& what) const {
    throw FileError("nodtamp: safetensors file '" + source_ + "': " + what);
  }

  const TensorInfo* find(std::string_view name) const {
    const auto it = index_.find(name);
    return it == index_.end() ? nullptr : &tensors_[it->second];
  }

  template <class Stored, class T>
  static void copy_convert(const std::byte* data, std::vector<T>& out) {
    for (std::size_t i = 0; i < out.size(); ++i) {
      Stored value;
      std::memcpy(&value, data + i * sizeof(Stored), sizeof(Stored));  // unaligned-safe
      out[i] = static_cast<T>(value);
    }
  }

  template <class Stored, class T>
  void copy_convert_integer(const std::byte* data, std::vector<T>& out, const std::string& name) const {
    for (std::size_t i = 0; i < out.size(); ++i) {
      Stored value;
      std::memcpy(&value, data + i * sizeof(Stored), sizeof(Stored));
      if (value < static_cast<Stored>(std::numeric_limits<T>::min()) ||
          value > static_cast<Stored>(std::numeric_limits<T>::max()))
        error("tensor '" + name + "' has a value that does not fit the requested integer type");
      out[i] = static_cast<T>(value);
    }
  }

  void validate() {
    if (bytes_.size() < 8)
      error("truncated: " + std::to_string(bytes_.size()) + " bytes, fewer than the 8-byte header length");
    std::uint64_t header_length = 0;
    for (int i = 7; i >= 0; --i) header_length = (header_length << 8) | std::to_integer<std::uint64_t>(bytes_[i]);
    if (header_length > detail::kMaxHeaderBytes)
      error("header length " + std::to_string(header_length) + " exceeds the limit of " +
            std::to_string(detail::kMaxHeaderBytes) + " bytes");
    if (header_length > bytes_.size() - 8)
      error("truncated: header length " + std::to_string(header_length) + " but only " +
            std::to_string(bytes_.size() - 8) + " bytes follow the length field");
    if (header_length < 2) error("header of " + std::to_string(header_length) + " bytes cannot hold a JSON object");
    data_start_ = 8 + static_cast<std::size_t>(header_length);
    const std::size_t data_size = bytes_.size() - data_start_;
    const std::string_view header(reinterpret_cast<const char*>(bytes_.data() + 8),
                                  static_cast<std::size_t>(header_length));
    const detail::JsonValue root = detail::JsonParser(header, source_).parse_document();
    if (root.kind != detail::JsonValue::Kind::kObject) error("the header is not a JSON object");

    for (std::size_t entry = 0; entry < root.keys.size(); ++entry) {
      const std::string& key = root.keys[entry];
      const detail::JsonValue& value = root.members[entry];
      if (key == "__metadata__") {
        if (value.kind != detail::JsonValue::Kind::kObject) error("__metadata__ is not an object");
        for (std::size_t m = 0; m < value.keys.size(); ++m) {
          const std::string& meta_key = value.keys[m];
          const detail::JsonValue& meta_value = value.members[m];
          if (meta_value.kind != detail::JsonValue::Kind::kString)
            error("__metadata__ value of '" + meta_key + "' is not a string");
          metadata_[meta_key] = meta_value.text;
        }
        continue;
      }
      tensors_.push_back(parse_entry(key, value, data_size));
    }
    std::sort(tensors_.begin(), tensors_.end(), [](const TensorInfo& a, const TensorInfo& b) {
      return a.begin != b.begin ? a.begin < b.begin : a.end < b.end;
    });
    for (std::size_t i = 0; i < tensors_.size(); ++i) index_.emplace(tensors_[i].name, i);
    std::size_t expected_begin = 0;
    for (const auto& t : tensors_) {
      if (t.begin < expected_begin)
        error("tensor '" + t.name + "' data [" + std::to_string(t.begin) + ", " + std::to_string(t.end) +
              ") overlaps the previous tensor, which ends at " + std::to_string(expected_begin));
      if (t.begin > expected_begin)
        error("hole in the data buffer before tensor '" + t.name + "': bytes [" + std::to_string(expected_begin) +
              ", " + std::to_string(t.begin) + ") belong to no tensor");
      expected_begin = t.end;
    }
    if (expected_begin != data_size)
      error("the data buffer has " + std::to_string(data_size) + " bytes but the tensors cover " +
            std::to_string(expected_begin) + (expected_begin < data_size ? " (trailing bytes)" : ""));
  }

  TensorInfo parse_entry(const std::string& name, const detail::JsonValue& value, std::size_t data_size) const {
    using Kind = detail::JsonValue::Kind;
    if (value.kind != Kind::kObject) error("entry '" + name + "' is not an object");
    TensorInfo t;
    t.name = name;
    const detail::JsonValue* dtype = nullptr;
    const detail::JsonValue* shape = nullptr;
    const detail::JsonValue* offsets = nullptr;
    for (std::size_t m = 0; m < value.keys.size(); ++m) {
      const std::string& key = value.keys[m];
      const detail::JsonValue& member = value.members[m];
      if (key == "dtype") dtype = &member;
      else if (key == "shape") shape = &member;
      else if (key == "data_offsets") offsets = &member;
      else error("entry '" + name + "' has an unknown field '" + key + "'");
    }
    if (!dtype || !shape || !offsets) error("entry '" + name + "' lacks dtype, shape or data_offsets");
    if (dtype->kind != Kind::kString || !detail::parse_dtype(dtype->text, t.dtype))
      error("entry '" + name + "' has an unknown dtype" + (dtype->kind == Kind::kString ? " '" + dtype->text + "'" : ""));
    if (shape->kind != Kind::kArray) error("entry '" + name + "': shape is not an array");
    // The element count must stay representable: bound it by the data size so that no product overflows.
    std::uint64_t count = 1;
    bool empty = false;
    for (const auto& dim : shape->elements) {
      if (dim.kind != Kind::kInteger) error("entry '" + name + "': shape holds a non-integer");
      if (dim.integer > static_cast<std::uint64_t>(std::numeric_limits<std::int64_t>::max()))
        error("entry '" + name + "': dimension too large");
      t.shape.push_back(static_cast<std::int64_t>(dim.integer));
      if (dim.integer == 0) empty = true;
      else if (!empty && count > data_size / dim.integer)
        error("entry '" + name + "': shape " + shape_string(t.shape) + "... needs more bytes than the file holds");
      else if (!empty) count *= dim.integer;
    }
    if (empty) count = 0;
    if (offsets->kind != Kind::kArray || offsets->elements.size() != 2 ||
        offsets->elements[0].kind != Kind::kInteger || offsets->elements[1].kind != Kind::kInteger)
      error("entry '" + name + "': data_offsets is not a pair of integers");
    const std::uint64_t begin = offsets->elements[0].integer;
    const std::uint64_t end = offsets->elements[1].integer;
    if (begin > end) error("entry '" + name + "': data_offsets begin > end");
    if (end > data_size)
      error("entry '" + name + "': data_offsets end " + std::to_string(end) + " exceeds the data buffer of " +
            std::to_string(data_size) + " bytes (truncated file?)");
    const std::uint64_t element_bytes = dtype_size(t.dtype);
    if (count * element_bytes != end - begin)  // count <= data_size (checked above), so no overflow
      error("entry '" + name + "': " + std::to_string(end - begin) + " bytes for dtype " + dtype_name(t.dtype) +
            " and shape " + shape_string(t.shape));
    t.begin = static_cast<std::size_t>(begin);
    t.end = static_cast<std::size_t>(end);
    return t;
  }

  std::string source_;
  std::vector<std::byte> bytes_;
  std::size_t data_start_ = 0;
  std::vector<TensorInfo> tensors_;
  std::map<std::string, std::string> metadata_;
  std::map<std::string, std::size_t, std::less<>> index_;
};

/// Builds a safetensors file: add tensors (row-major data), then write. Names must be unique and non-empty.
class SafetensorsWriter {
 public:
  /// Adds a tensor from raw little-endian bytes; bytes.size() must equal dtype_size * prod(shape).
  void add_raw(const std::string& name, Dtype dtype, const std::vector<std::int64_t>& shape,
               std::span<const std::byte> bytes) {
    if (name.empty() || name == "__metadata__") nodtamp::detail::fail("safetensors writer: invalid tensor name '" + name + "'");
    for (const auto& entry : entries_)
      if (entry.name == name) nodtamp::detail::fail("safetensors writer: duplicate tensor name '" + name + "'");
    std::size_t count = 1;
    for (auto d : shape) {
      if (d < 0) nodtamp::detail::fail("safetensors writer: negative dimension in '" + name + "'");
      count *= static_cast<std::size_t>(d);
    }
    if (count * dtype_size(dtype) != bytes.size())
      nodtamp::detail::fail("safetensors writer: tensor '" + name + "' has " + std::to_string(bytes.size()) +
                            " bytes, expected " + std::to_string(count * dtype_size(dtype)));
    entries_.push_back({name, dtype, shape, std::vector<std::byte>(bytes.begin(), bytes.end())});
  }

  /// Adds a tensor of floats, doubles, int64 or int32 (the dtype follows T).
  template <class T>
  void add(const std::string& name, const std::vector<std::int64_t>& shape, std::span<const T> values) {
    static_assert(detail::kIsSupportedScalar<T>, "add<T>: T must be float, double, int64_t or int32_t");
    constexpr Dtype dtype = std::is_same_v<T, float>    ? Dtype::kF32
                            : std::is_same_v<T, double> ? Dtype::kF64
                            : std::is_same_v<T, std::int64_t> ? Dtype::kI64
                                                              : Dtype::kI32;
    add_raw(name, dtype, shape, std::as_bytes(values));
  }

  /// Adds an Eigen matrix as a [rows, cols] tensor in row-major order (out[r][c] = m(r, c)).
  template <class Derived>
  void add_matrix(const std::string& name, const Eigen::MatrixBase<Derived>& m) {
    using Scalar = typename Derived::Scalar;
    std::vector<Scalar> data(static_cast<std::size_t>(m.size()));
    for (Eigen::Index r = 0; r < m.rows(); ++r)
      for (Eigen::Index c = 0; c < m.cols(); ++c) data[static_cast<std::size_t>(r * m.cols() + c)] = m(r, c);
    add<Scalar>(name, {static_cast<std::int64_t>(m.rows()), static_cast<std::int64_t>(m.cols())},
                std::span<const Scalar>(data));
  }

  void set_metadata(const std::string& key, const std::string& value) { metadata_[key] = value; }

  /// The complete file image; the header is padded with spaces to a multiple of 8 bytes.
  std::vector<std::byte> serialize() const {
    std::string header = "{";
    bool first = true;
    if (!metadata_.empty()) {
      header += "\"__metadata__\":{";
      bool first_meta = true;
      for (const auto& [key, value] : metadata_) {
        // Appends one piece at a time (GCC 12 misreports -Wrestrict on chained string concatenation).
        if (!first_meta) header.push_back(',');
        header.append(detail::json_quote(key));
        header.push_back(':');
        header.append(detail::json_quote(value));
        first_meta = false;
      }
      header.push_back('}');
      first = false;
    }
    std::size_t offset = 0;
    for (const auto& entry : entries_) {
      if (!first) header.push_back(',');
      header.append(detail::json_quote(entry.name));
      header.append(":{\"dtype\":\"");
      header.append(dtype_name(entry.dtype));
      header.append("\",\"shape\":[");
      for (std::size_t i = 0; i < entry.shape.size(); ++i) {
        if (i) header.push_back(',');
        header.append(std::to_string(entry.shape[i]));
      }
      header.append("],\"data_offsets\":[");
      header.append(std::to_string(offset));
      header.push_back(',');
      header.append(std::to_string(offset + entry.bytes.size()));
      header.append("]}");
      offset += entry.bytes.size();
      first = false;
    }
    header += "}";
    while ((8 + header.size()) % 8 != 0) header += ' ';
    std::vector<std::byte> out(8 + header.size() + offset);
    std::uint64_t length = header.size();
    for (int i = 0; i < 8; ++i) out[static_cast<std::size_t>(i)] = static_cast<std::byte>((length >> (8 * i)) & 0xFF);
    std::memcpy(out.data() + 8, header.data(), header.size());
    std::size_t position = 8 + header.size();
    for (const auto& entry : entries_) {
      if (!entry.bytes.empty()) std::memcpy(out.data() + position, entry.bytes.data(), entry.bytes.size());
      position += entry.bytes.size();
    }
    return out;
  }

  /// Writes the file; throws FileError when it cannot be written.
  void write(const std::filesystem::path& path) const {
    const std::vector<std::byte> image = serialize();
    std::ofstream stream(path, std::ios::binary | std::ios::trunc);
    if (!stream) throw FileError("nodtamp: cannot open '" + path.string() + "' for writing");
    stream.write(reinterpret_cast<const char*>(image.data()), static_cast<std::streamsize>(image.size()));
    if (!stream) throw FileError("nodtamp: cannot write '" + path.string() + "'");
  }

 private:
  struct Entry {
    std::string name;
    Dtype dtype;
    std::vector<std::int64_t> shape;
    std::vector<std::byte> bytes;
  };
  std::vector<Entry> entries_;
  std::map<std::string, std::string> metadata_;
};

}  // namespace nodtamp::io
