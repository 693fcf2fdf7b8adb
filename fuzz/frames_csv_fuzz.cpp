// A recording's frames.csv (RecordingReader::open), in a directory that also holds one
// valid frame, so that entries naming it go on to probe_size and read_frame.
#include <cstdint>
#include <vector>

#include "drivers/recording.hpp"
#include "fuzz/fuzz_util.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace uvdar;
  static const std::string dir = [] {
    const std::string d = fuzz::scratch_dir() + "/rec";
    std::filesystem::create_directories(d);
    const std::string pgm = "P5\n4 2\n255\n01234567";
    fuzz::write_file(d + "/f.pgm", reinterpret_cast<const std::uint8_t*>(pgm.data()), pgm.size());
    return d;
  }();
  fuzz::write_file(dir + "/frames.csv", data, size);
  drivers::RecordingReader reader;
  if (!reader.open(dir).empty()) return 0;
  int w = 0, h = 0;
  if (!reader.probe_size(w, h).empty()) return 0;
  std::vector<std::uint8_t> frame(std::size_t(w) * std::size_t(h));
  for (std::size_t i = 0; i < reader.entries().size() && i < 4; ++i) (void)reader.read_frame(i, frame.data(), w, h);
  return 0;
}
