// A recording's PGM frames: the header (read_pgm_header through probe_size) and the pixels
// (read_frame, 8- and 16-bit), as the replay camera reads them.
#include <cstdint>
#include <vector>

#include "drivers/recording.hpp"
#include "fuzz/fuzz_util.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace uvdar;
  static const std::string dir = [] {
    const std::string d = fuzz::scratch_dir() + "/rec";
    std::filesystem::create_directories(d);
    const std::string csv = "seq,t_trigger_ns,exposure_us,file\n1,1000,1000,f.pgm\n";
    fuzz::write_file(d + "/frames.csv", reinterpret_cast<const std::uint8_t*>(csv.data()), csv.size());
    return d;
  }();
  fuzz::write_file(dir + "/f.pgm", data, size);
  drivers::RecordingReader reader;
  if (!reader.open(dir).empty()) std::abort();  // the fixed frames.csv is valid
  int w = 0, h = 0;
  if (!reader.probe_size(w, h).empty()) return 0;
  // probe_size admits at most pipeline::kMaxFramePixels: the buffer the replay pool holds.
  std::vector<std::uint8_t> frame(std::size_t(w) * std::size_t(h));
  (void)reader.read_frame(0, frame.data(), w, h);
  return 0;
}
