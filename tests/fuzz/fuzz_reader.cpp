// libFuzzer target for one file reader of the library (bench/fuzz.sh builds one binary per
// reader with -DJAMPACK_FUZZ_READER=<n>). Every reader takes a path, so each input is written to
// a private file first. A reader may refuse an input only with jampack::Error (a one-line
// message for the user); any other exception, a crash, a leak or undefined behaviour (ASan and
// UBSan are on) is a finding.
#include "jampack/core/error.h"
#include "jampack/io/formats.h"
#include "jampack/io/lammps_import.h"
#include "jampack/io/state_file.h"

#include <unistd.h>

#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <exception>
#include <fstream>
#include <string>

namespace {

// 1 .jpk, 2 extended XYZ, 3 LAMMPS data, 4 LAMMPS dump, 5 LAMMPS pair/local (with a fixed
// 2-particle dump frame), 6 x y z r table, 7 radii file.
#ifndef JAMPACK_FUZZ_READER
#error "define JAMPACK_FUZZ_READER"
#endif

std::string Scratch(const char* ext) {
  const char* dir = std::getenv("JAMPACK_FUZZ_DIR");
  return std::string(dir ? dir : "/tmp") + "/jampack-fuzz-" + std::to_string(getpid()) + ext;
}

void Write(const std::string& path, const std::uint8_t* data, std::size_t size) {
  std::FILE* f = std::fopen(path.c_str(), "wb");
  if (!f) std::abort();
  if (size && std::fwrite(data, 1, size, f) != size) std::abort();
  std::fclose(f);
}

const char* Extension() {
  switch (JAMPACK_FUZZ_READER) {
    case 1: return ".jpk";
    case 2: return ".xyz";
    case 3: return ".data";
    case 4: case 5: return ".dump";
    case 6: return ".txt";
    default: return ".radii";
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static const std::string path = Scratch(Extension());
  Write(path, data, size);
  try {
    switch (JAMPACK_FUZZ_READER) {
      case 1: jampack::ReadStateFile(path); break;
      case 2: jampack::ReadExtendedXyz(path); break;
      case 3: jampack::ReadLammpsData(path); break;
      case 4: jampack::ReadLammpsDumpFrame(path); break;
      case 5: {
        static const std::string frame_path = Scratch(".frame.dump");
        static bool written = false;
        if (!written) {
          const std::string frame =
              "ITEM: TIMESTEP\n0\nITEM: NUMBER OF ATOMS\n2\nITEM: BOX BOUNDS pp pp pp\n0 1\n0 1\n0 1\n"
              "ITEM: ATOMS id x y z radius\n1 0.2 0.5 0.5 0.15\n2 0.48 0.5 0.5 0.15\n";
          Write(frame_path, reinterpret_cast<const std::uint8_t*>(frame.data()), frame.size());
          written = true;
        }
        jampack::LammpsFrame f = jampack::ReadLammpsDumpFrame(frame_path);
        jampack::ReadLammpsPairLocal(path, f);
        break;
      }
      case 6: jampack::ReadXyzrTable(path); break;
      default: jampack::ReadRadiiFile(path); break;
    }
  } catch (const jampack::Error&) {
    // refused with a message: the expected outcome for a malformed file
  } catch (const std::exception& e) {
    std::fprintf(stderr, "reader %d threw a non-Error exception: %s\n", JAMPACK_FUZZ_READER, e.what());
    std::abort();
  }
  return 0;
}
