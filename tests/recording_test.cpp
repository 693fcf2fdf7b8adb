#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>

#include "drivers/recording.hpp"
#include "test_util.hpp"

using namespace uvdar::drivers;
namespace fs = std::filesystem;

namespace {
std::string temp_dir(const std::string& name) {
  const fs::path p = fs::temp_directory_path() / ("uvdar-test-" + name + "-" + std::to_string(::getpid()));
  fs::remove_all(p);
  return p.string();
}
}  // namespace

TEST(Recording, WriteThenReadBack) {
  const std::string dir = temp_dir("rec");
  uvdar::test::Image img(64, 32, 7);
  img.at(10, 5) = 200;
  RecordingWriter w;
  ASSERT_EQ(w.open(dir), "");
  ASSERT_EQ(w.write(img.view(), 5, 1000, 1000), "");
  img.at(11, 5) = 201;
  ASSERT_EQ(w.write(img.view(), 7, 34000000, 500), "");  // seq 6 missing: a gap
  w.close();
  std::ifstream csv(dir + "/frames.csv");
  std::string header;
  std::getline(csv, header);
  EXPECT_EQ(header, "seq,t_trigger_ns,exposure_us,file");

  RecordingReader r;
  ASSERT_EQ(r.open(dir), "");
  ASSERT_EQ(r.entries().size(), 2u);
  EXPECT_EQ(r.entries()[1].seq, 7u);
  EXPECT_EQ(r.entries()[1].t_trigger_ns, 34000000);
  EXPECT_EQ(r.entries()[1].exposure_us, 500u);
  int wd = 0, ht = 0;
  ASSERT_EQ(r.probe_size(wd, ht), "");
  EXPECT_EQ(wd, 64);
  EXPECT_EQ(ht, 32);
  std::vector<std::uint8_t> buf(64 * 32);
  ASSERT_EQ(r.read_frame(1, buf.data(), 64, 32), "");
  EXPECT_EQ(buf, img.px);
  fs::remove_all(dir);
}

TEST(Recording, Reads16BitPgmScaledByMaxval) {
  const std::string dir = temp_dir("rec16");
  fs::create_directories(dir);
  {
    std::ofstream f(dir + "/a.pgm", std::ios::binary);
    f << "P5\n# a comment\n2 1\n4095\n";
    const unsigned char px[] = {0x0f, 0xff, 0x08, 0x00};  // 4095, 2048
    f.write(reinterpret_cast<const char*>(px), 4);
    std::ofstream csv(dir + "/frames.csv");
    csv << "seq,t_trigger_ns,exposure_us,file,extra\n3,100,1000,a.pgm,ignored\n";
  }
  RecordingReader r;
  ASSERT_EQ(r.open(dir), "");
  std::uint8_t out[2];
  ASSERT_EQ(r.read_frame(0, out, 2, 1), "");
  EXPECT_EQ(out[0], 255);
  EXPECT_EQ(out[1], 127);
  fs::remove_all(dir);
}

TEST(Recording, MalformedCsvNamesFileAndLine) {
  const std::string dir = temp_dir("bad");
  fs::create_directories(dir);
  {
    std::ofstream csv(dir + "/frames.csv");
    csv << "seq,t_trigger_ns,exposure_us,file\n1,100,1000,a.pgm\n2,abc,1000,b.pgm\n";
  }
  RecordingReader r;
  const std::string err = r.open(dir);
  EXPECT_NE(err.find("frames.csv:3:"), std::string::npos) << err;
  {
    std::ofstream csv(dir + "/frames.csv");
    csv << "seq,t_trigger_ns,exposure_us,file\n5,100,1000,a.pgm\n5,200,1000,b.pgm\n";
  }
  EXPECT_NE(r.open(dir).find("does not increase"), std::string::npos);
  {
    std::ofstream csv(dir + "/frames.csv");
    csv << "frame,time\n";
  }
  EXPECT_NE(r.open(dir).find(":1: header"), std::string::npos);
  EXPECT_NE(r.open(dir + "/missing").find("cannot open"), std::string::npos);
  fs::remove_all(dir);
}

TEST(Recording, BrokenFrameIsAnErrorNotACrash) {
  const std::string dir = temp_dir("broken");
  fs::create_directories(dir);
  {
    std::ofstream csv(dir + "/frames.csv");
    csv << "seq,t_trigger_ns,exposure_us,file\n1,100,1000,a.pgm\n2,200,1000,b.pgm\n3,300,1000,c.pgm\n";
    std::ofstream a(dir + "/a.pgm", std::ios::binary);
    a << "P5\n4 4\n255\n" << std::string(16, 'x');
    std::ofstream b(dir + "/b.pgm", std::ios::binary);
    b << "P5\n4 4\n255\n" << std::string(5, 'x');  // truncated
    std::ofstream c(dir + "/c.pgm", std::ios::binary);
    c << "P2\n4 4\n255\n";  // ASCII PGM: not supported
  }
  RecordingReader r;
  ASSERT_EQ(r.open(dir), "");
  std::uint8_t buf[16];
  EXPECT_EQ(r.read_frame(0, buf, 4, 4), "");
  EXPECT_NE(r.read_frame(1, buf, 4, 4).find("truncated"), std::string::npos);
  EXPECT_NE(r.read_frame(2, buf, 4, 4).find("not a binary PGM"), std::string::npos);
  EXPECT_NE(r.read_frame(0, buf, 2, 8).find("expected 2x8"), std::string::npos);
  fs::remove_all(dir);
}

TEST(Recording, Large16BitFrameIsReadAcrossChunksWhateverTheHeaderLength) {
  // read_frame reads 4 KiB at a time; a header of odd length splits a sample across two
  // reads. Every pixel must come out right either way, and a file one byte short is truncated.
  for (const std::string& header : {std::string("P5\n100 60\n65535\n"), std::string("P5\n# odd \n100 60\n65535\n")}) {
    const std::string dir = temp_dir("rec16big");
    fs::create_directories(dir);
    std::vector<std::uint8_t> expected(100 * 60);
    {
      std::ofstream f(dir + "/a.pgm", std::ios::binary);
      std::ofstream g(dir + "/short.pgm", std::ios::binary);
      f << header;
      g << header;
      for (std::size_t k = 0; k < expected.size(); ++k) {
        const unsigned v = unsigned(k * 37u % 65536u);
        const char px[2] = {char(v >> 8), char(v & 0xff)};
        f.write(px, 2);
        g.write(px, k + 1 == expected.size() ? 1 : 2);
        expected[k] = std::uint8_t(v * 255u / 65535u);
      }
      std::ofstream csv(dir + "/frames.csv");
      csv << "seq,t_trigger_ns,exposure_us,file\n1,100,1000,a.pgm\n2,200,1000,short.pgm\n";
    }
    RecordingReader r;
    ASSERT_EQ(r.open(dir), "");
    std::vector<std::uint8_t> out(expected.size());
    ASSERT_EQ(r.read_frame(0, out.data(), 100, 60), "") << header;
    EXPECT_EQ(out, expected) << "header of " << header.size() << " bytes";
    EXPECT_NE(r.read_frame(1, out.data(), 100, 60).find("truncated"), std::string::npos);
    fs::remove_all(dir);
  }
}
