#include <gtest/gtest.h>

#include "pipeline/code_book.hpp"

using uvdar::pipeline::CodeBook;

TEST(CodeBook, ReadsTheSeedSequenceFile) {
  auto r = CodeBook::load(std::string(UVDAR_SHARED_DIR) + "/data/sequences_L12.txt");
  if (!r.ok() && r.error.find("cannot open") != std::string::npos)
    r = CodeBook::load(std::string(UVDAR_SOURCE_DIR) + "/config/sequences_L12.txt");
  ASSERT_TRUE(r.ok()) << r.error;
  EXPECT_EQ(r.book.size(), 12);
  EXPECT_EQ(r.book.length(), 12);
  const CodeBook builtin = CodeBook::builtin_l12();
  for (int i = 0; i < 12; ++i) EXPECT_EQ(r.book.code(i), builtin.code(i)) << "code " << i;
  EXPECT_EQ(builtin.min_cyclic_distance(), 3);
}

TEST(CodeBook, CommentsBlankLinesAndSpaces) {
  auto r = CodeBook::parse("# header\n\n 1, 0,1 # trailing\n0,0,1\r\n", "t.txt");
  ASSERT_TRUE(r.ok()) << r.error;
  EXPECT_EQ(r.book.size(), 2);
  EXPECT_EQ(r.book.code(0), (std::vector<std::uint8_t>{1, 0, 1}));
}

TEST(CodeBook, RejectsMalformedFilesWithTheLineNumber) {
  auto r = CodeBook::parse("1,0,1\n# c\n1,0\n", "codes.txt");
  EXPECT_FALSE(r.ok());
  EXPECT_EQ(r.error.rfind("codes.txt:3:", 0), 0u) << r.error;
  r = CodeBook::parse("1,0,2\n", "codes.txt");
  EXPECT_EQ(r.error.rfind("codes.txt:1:", 0), 0u) << r.error;
  r = CodeBook::parse("1,,0\n", "codes.txt");
  EXPECT_FALSE(r.ok());
  r = CodeBook::parse("# only comments\n", "codes.txt");
  EXPECT_FALSE(r.ok());
  r = CodeBook::load("/nonexistent/codes.txt");
  EXPECT_NE(r.error.find("cannot open"), std::string::npos);
}
