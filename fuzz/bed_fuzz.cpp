// libFuzzer target: the bed-file reader (HDF5) on arbitrary bytes written to a file.
// Seed it with real bed files (fuzz/run.sh does). A crash, a hang or a sanitizer report
// is a bug; std::runtime_error naming the file is the expected answer.
// Build and run: fuzz/run.sh bed [SECONDS]
#include <unistd.h>

#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <exception>
#include <string>

#include "bed_io/bed_io.hpp"
#include "powderbed/materials.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static const std::string path = "/tmp/powderbed_bed_fuzz_" + std::to_string(::getpid()) + ".h5";
  std::FILE* f = std::fopen(path.c_str(), "wb");
  if (!f) return 0;
  std::fwrite(data, 1, size, f);
  std::fclose(f);
  try {
    powderbed::MaterialTable mats;
    powderbed::BedExtra extra;
    (void)powderbed::readBedFile(path, mats, &extra);
  } catch (const std::exception&) {
  }
  return 0;
}
