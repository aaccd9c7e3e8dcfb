// libFuzzer target for the safetensors reader: any byte string must parse or throw nodtamp::FileError; every
// accepted tensor must then be readable (converted to double where its dtype allows). Build and run with
// scripts/fuzz (clang, -fsanitize=fuzzer,address,undefined).
#include <nodtamp/io/safetensors.hpp>

#include <cstddef>
#include <cstdint>
#include <vector>

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  std::vector<std::byte> bytes(size);
  for (std::size_t i = 0; i < size; ++i) bytes[i] = static_cast<std::byte>(data[i]);
  try {
    const auto file = nodtamp::io::SafetensorsFile::parse(std::move(bytes), "fuzz");
    for (const auto& tensor : file.tensors()) {
      (void)file.raw(tensor.name);
      try {
        const auto values = file.values<double>(tensor.name);
        if (values.size() != tensor.element_count()) __builtin_trap();
      } catch (const nodtamp::FileError&) {
        // wrong dtype for a float read: a clean error is the expected outcome
      }
    }
  } catch (const nodtamp::FileError&) {
  }
  return 0;
}
