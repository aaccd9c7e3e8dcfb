// libFuzzer target for the NDF weight loader (descriptor/neural/vn_network.hpp, NdfWeights::from_safetensors on
// top of the safetensors reader): any byte string must load or throw nodtamp::FileError. Accepted weights have
// positive widths, finite values and a descriptor length that matches the widths.
#include <nodtamp/descriptor/neural/vn_network.hpp>

#include "fuzz_support.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using nodtamp::fuzz::check;
  std::vector<std::byte> bytes(size);
  for (std::size_t i = 0; i < size; ++i) bytes[i] = static_cast<std::byte>(data[i]);
  try {
    const auto file = nodtamp::io::SafetensorsFile::parse(std::move(bytes), "fuzz");
    const auto w = nodtamp::descriptor::neural::NdfWeights::from_safetensors(file);
    check(w.encoder_hidden > 0 && w.latent_dim > 0 && w.decoder_hidden > 0);
    check(w.fc_in.cols() == 1 + 2 * w.latent_dim && w.fc_in.rows() == w.decoder_hidden);
    check(w.fc_pos.allFinite() && w.fc_in.allFinite() && std::isfinite(w.fc_out_bias));
  } catch (const nodtamp::FileError&) {
  }
  return 0;
}
