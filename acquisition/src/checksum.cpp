// SHA-256 of an input file, for the provenance every output records.
#include <nettle/sha2.h>

#include <array>
#include <cstdint>
#include <cstdio>
#include <fstream>

#include "bcg/acquisition.hpp"
#include "readers.hpp"

namespace bcg::acquisition {
namespace {

std::string hex_digest(sha256_ctx& context) {
  std::array<std::uint8_t, SHA256_DIGEST_SIZE> digest;
  sha256_digest(&context, digest.size(), digest.data());
  std::string hex;
  for (std::uint8_t byte : digest) {
    char text[3];
    std::snprintf(text, sizeof text, "%02x", byte);
    hex += text;
  }
  return hex;
}

}  // namespace

std::string file_sha256(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) fail_data(path.string(), "a file that cannot be opened for reading", "a readable file");
  sha256_ctx context;
  sha256_init(&context);
  std::array<char, 1 << 16> buffer;  // streamed: memory stays bounded for any file size
  while (in) {
    in.read(buffer.data(), buffer.size());
    if (in.gcount() > 0)
      sha256_update(&context, std::size_t(in.gcount()), reinterpret_cast<const std::uint8_t*>(buffer.data()));
  }
  if (in.bad()) fail_data(path.string(), "a read error", "a readable file");
  return hex_digest(context);
}

std::string text_sha256(std::string_view text) {
  sha256_ctx context;
  sha256_init(&context);
  sha256_update(&context, text.size(), reinterpret_cast<const std::uint8_t*>(text.data()));
  return hex_digest(context);
}

std::string detail::following_sha256(LoadProgress& progress) {
  sha256_ctx context;
  sha256_init(&context);
  const char* data = nullptr;
  std::size_t hashed = 0, loaded = 0;
  while (progress.wait_beyond(hashed, data, loaded)) {
    sha256_update(&context, loaded - hashed, reinterpret_cast<const std::uint8_t*>(data + hashed));
    hashed = loaded;
  }
  return hex_digest(context);
}

}  // namespace bcg::acquisition
