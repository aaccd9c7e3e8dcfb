// The safetensors reader and writer: round trips, the oracle files, and every class of malformed file.
#include <gtest/gtest.h>
#include <nodtamp/io/safetensors.hpp>

#include <cstdint>
#include <cstring>
#include <random>
#include <string>
#include <vector>

namespace nodtamp {
namespace {

using io::Dtype;
using io::SafetensorsFile;
using io::SafetensorsWriter;

std::vector<std::byte> image(const std::string& header, std::size_t data_bytes) {
  std::vector<std::byte> out(8 + header.size() + data_bytes, std::byte{0});
  const std::uint64_t n = header.size();
  for (int i = 0; i < 8; ++i) out[static_cast<std::size_t>(i)] = static_cast<std::byte>((n >> (8 * i)) & 0xFF);
  std::memcpy(out.data() + 8, header.data(), header.size());
  return out;
}

/// Parses and expects a FileError whose message contains `needle`.
void expect_error(const std::vector<std::byte>& bytes, const std::string& needle) {
  try {
    SafetensorsFile::parse(bytes, "case");
    ADD_FAILURE() << "accepted a malformed file; expected an error about: " << needle;
  } catch (const FileError& e) {
    EXPECT_NE(std::string(e.what()).find(needle), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("'case'"), std::string::npos) << "the message names the file";
  }
}

SafetensorsWriter sample_writer() {
  SafetensorsWriter writer;
  const std::vector<float> f = {1.5f, -2.0f, 3.25f, 0.0f, 1e-8f, 7.0f};
  const std::vector<double> d = {1.0 / 3.0, -1e300};
  const std::vector<std::int64_t> i = {-5, 0, 1LL << 40};
  writer.add<float>("weights", {2, 3}, f);
  writer.add<double>("doubles", {2}, d);
  writer.add<std::int64_t>("indices", {3, 1}, i);
  writer.add<float>("empty", {0, 4}, std::span<const float>());
  writer.set_metadata("note", "quote \" backslash \\ newline \n tab \t");
  return writer;
}

TEST(Safetensors, RoundTripKeepsValuesShapesDtypesAndMetadata) {
  const auto file = SafetensorsFile::parse(sample_writer().serialize(), "mem");
  ASSERT_EQ(file.tensors().size(), 4u);
  EXPECT_EQ(file.info("weights").dtype, Dtype::kF32);
  EXPECT_EQ(file.info("weights").shape, (std::vector<std::int64_t>{2, 3}));
  EXPECT_EQ(file.values<float>("weights"), (std::vector<float>{1.5f, -2.0f, 3.25f, 0.0f, 1e-8f, 7.0f}));
  EXPECT_EQ(file.values<double>("doubles")[0], 1.0 / 3.0);
  EXPECT_EQ(file.values<std::int64_t>("indices")[2], 1LL << 40);
  EXPECT_EQ(file.info("empty").element_count(), 0u);
  EXPECT_TRUE(file.values<float>("empty").empty());
  EXPECT_EQ(file.metadata().at("note"), "quote \" backslash \\ newline \n tab \t");
  const Eigen::MatrixXf m = file.matrix<float>("weights", 2, 3);
  EXPECT_EQ(m(1, 0), 0.0f);  // row-major: tensor[1][0] is the 4th value
  EXPECT_EQ(m(0, 2), 3.25f);
  EXPECT_EQ(file.values<float>("doubles")[0], static_cast<float>(1.0 / 3.0));  // F64 -> float converts
}

TEST(Safetensors, HeaderIsPaddedToEightBytes) {
  const auto bytes = sample_writer().serialize();
  std::uint64_t n = 0;
  for (int i = 7; i >= 0; --i) n = (n << 8) | std::to_integer<std::uint64_t>(bytes[static_cast<std::size_t>(i)]);
  EXPECT_EQ((8 + n) % 8, 0u);
}

TEST(Safetensors, ReadsTheOracleFiles) {
  const auto weights = SafetensorsFile::read(std::string(NODTAMP_TEST_DATA_DIR) + "/ndf/small_dense/weights.safetensors");
  EXPECT_EQ(weights.tensors().size(), 55u);
  EXPECT_EQ(weights.metadata().at("variant"), "small_dense");
  const auto io = SafetensorsFile::read(std::string(NODTAMP_TEST_DATA_DIR) + "/ndf/small_dense/io.safetensors");
  EXPECT_EQ(io.info("knn_idx").dtype, Dtype::kI64);
  EXPECT_EQ(io.values<std::int64_t>("knn_idx").size(), 20000u);
}

TEST(Safetensors, WrongAccessGivesClearErrors) {
  const auto file = SafetensorsFile::parse(sample_writer().serialize(), "mem");
  EXPECT_THROW(file.info("nope"), FileError);
  EXPECT_THROW(file.values<std::int64_t>("weights"), FileError);  // F32 is not an integer tensor
  EXPECT_THROW(file.values<float>("indices"), FileError);         // I64 is not a float tensor
  const std::vector<std::int64_t> wrong = {3, 2};
  EXPECT_THROW(file.values<float>("weights", &wrong), FileError);
  EXPECT_THROW(file.matrix<float>("weights", 3, 2), FileError);
  EXPECT_THROW(SafetensorsFile::read("/nonexistent/file.safetensors"), FileError);
}

TEST(Safetensors, WriterRejectsBadTensors) {
  SafetensorsWriter writer;
  const std::vector<float> v = {1, 2, 3};
  EXPECT_THROW(writer.add<float>("a", {2, 2}, v), InvalidArgument);
  writer.add<float>("a", {3}, v);
  EXPECT_THROW(writer.add<float>("a", {3}, v), InvalidArgument);
  EXPECT_THROW(writer.add<float>("__metadata__", {3}, v), InvalidArgument);
  EXPECT_THROW(writer.add<float>("", {3}, v), InvalidArgument);
}

TEST(Safetensors, TruncatedAndOversizedFilesAreRejected) {
  const auto good = sample_writer().serialize();
  for (std::size_t size = 0; size < good.size(); ++size) {
    const std::vector<std::byte> prefix(good.begin(), good.begin() + static_cast<std::ptrdiff_t>(size));
    EXPECT_THROW(SafetensorsFile::parse(prefix, "case"), FileError) << "prefix of " << size << " bytes";
  }
  expect_error(std::vector<std::byte>(5), "fewer than the 8-byte");
  auto huge = good;
  huge[7] = std::byte{0x7F};
  expect_error(huge, "exceeds the limit");
  auto longer = good;
  longer[0] = static_cast<std::byte>(std::to_integer<int>(longer[0]) + 64);
  expect_error(longer, "");
  auto trailing = good;
  trailing.push_back(std::byte{0});
  expect_error(trailing, "trailing bytes");
}

TEST(Safetensors, MalformedHeadersAreRejectedWithTheReason) {
  const std::string entry = R"("t":{"dtype":"F32","shape":[2],"data_offsets":[0,8]})";
  EXPECT_NO_THROW(SafetensorsFile::parse(image("{" + entry + "}", 8), "ok"));
  expect_error(image("{" + entry, 8), "expected '}'");
  expect_error(image("[" + entry + "]", 8), "expected ']'");  // the root must be an object
  expect_error(image("{" + entry + ",}", 8), "expected a string key");
  expect_error(image("{" + entry + "," + entry + "}", 16), "duplicate key");
  expect_error(image(R"({"t":{"dtype":"F33","shape":[2],"data_offsets":[0,8]}})", 8), "unknown dtype 'F33'");
  expect_error(image(R"({"t":{"dtype":"F32","shape":[-2],"data_offsets":[0,8]}})", 8), "negative");
  expect_error(image(R"({"t":{"dtype":"F32","shape":[2.0],"data_offsets":[0,8]}})", 8), "only integers");
  expect_error(image(R"({"t":{"dtype":"F32","shape":[3],"data_offsets":[0,8]}})", 8), "8 bytes for dtype F32");
  expect_error(image(R"({"t":{"dtype":"F32","shape":[2],"data_offsets":[0,16]}})", 8), "exceeds the data buffer");
  expect_error(image(R"({"t":{"dtype":"F32","shape":[2],"data_offsets":[8,0]}})", 8), "begin > end");
  expect_error(image(R"({"t":{"dtype":"F32","shape":[2],"data_offsets":[0]}})", 8), "pair of integers");
  expect_error(image(R"({"t":{"dtype":"F32","shape":[2]}})", 8), "lacks");
  expect_error(image(R"({"t":{"dtype":"F32","shape":[2],"data_offsets":[0,8],"x":1}})", 8), "unknown field");
  expect_error(image(R"({"t":{"dtype":"F32","shape":[99999999999,99999999999],"data_offsets":[0,8]}})", 8),
               "needs more bytes");
  expect_error(image(R"({"t":{"dtype":"F32","shape":[18446744073709551616],"data_offsets":[0,8]}})", 8), "overflows");
  expect_error(image(R"({"a":{"dtype":"F32","shape":[2],"data_offsets":[0,8]},)"
                     R"("b":{"dtype":"F32","shape":[1],"data_offsets":[4,8]}})", 8), "overlaps");
  expect_error(image(R"({"a":{"dtype":"F32","shape":[1],"data_offsets":[4,8]}})", 8), "hole");
  expect_error(image(R"({"__metadata__":{"k":1}})", 0), "is not a string");
  expect_error(image(R"({"__metadata__":"x"})", 0), "not an object");
  expect_error(image("{\"a\x01\":1}", 0), "control character");
  expect_error(image(R"({"a\q":1})", 0), "bad escape");
  expect_error(image(R"({"a\ud800":1})", 0), "surrogate");
  expect_error(image(R"({"a":[[[[[[[[[[1]]]]]]]]]]})", 0), "nesting deeper");
  expect_error(image(R"({"a":01})", 0), "leading zeros");
  expect_error(image(R"({} x)", 0), "after the JSON object");
  expect_error(image(R"({"t":5})", 0), "is not an object");
  // Valid escapes and surrogate pairs decode to UTF-8.
  const auto file = SafetensorsFile::parse(image(R"({"__metadata__":{"k":"\u00e9\ud83d\ude00\/"}} )", 0), "ok");
  EXPECT_EQ(file.metadata().at("k"), "\xC3\xA9\xF0\x9F\x98\x80/");
}

TEST(Safetensors, RandomCorruptionsNeverCrash) {
  // A seeded, in-CI miniature of the libFuzzer target: flip, insert and delete bytes of a valid file; each
  // result must parse or throw FileError, and every accepted tensor must be readable.
  const auto good = sample_writer().serialize();
  std::mt19937_64 rng(42);
  int accepted = 0;
  for (int trial = 0; trial < 3000; ++trial) {
    auto bytes = good;
    const int edits = 1 + static_cast<int>(rng() % 4);
    for (int e = 0; e < edits; ++e) {
      const std::size_t at = rng() % bytes.size();
      switch (rng() % 3) {
        case 0: bytes[at] = static_cast<std::byte>(rng() & 0xFF); break;
        case 1: bytes.insert(bytes.begin() + static_cast<std::ptrdiff_t>(at), static_cast<std::byte>(rng() & 0xFF)); break;
        default: if (bytes.size() > 1) bytes.erase(bytes.begin() + static_cast<std::ptrdiff_t>(at)); break;
      }
    }
    try {
      const auto file = SafetensorsFile::parse(bytes, "fuzz");
      ++accepted;
      for (const auto& t : file.tensors()) {
        try {
          (void)file.values<double>(t.name);
        } catch (const FileError&) {
        }
      }
    } catch (const FileError&) {
    }
  }
  EXPECT_GT(accepted, 0) << "some corruptions (inside data bytes) must still be valid files";
  EXPECT_LT(accepted, 3000);
}

}  // namespace
}  // namespace nodtamp
