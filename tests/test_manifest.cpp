// The manifest of a study as labs write them: spreadsheets saved as CSV with
// quotes, byte-order marks, CRLF, semicolons or tabs; and the rows a study
// refuses before it starts, each named by its line.
#include <gtest/gtest.h>

#include "bcg/error.hpp"
#include "manifest.hpp"

namespace {

using bcg::tools::parse_manifest;
namespace fs = std::filesystem;

std::string refusal(const std::string& text) {
  try {
    (void)parse_manifest(text, "study/manifest.csv");
  } catch (const bcg::Error& e) {
    EXPECT_EQ(e.exit_code(), 1) << e.what();
    return e.what();
  }
  return "(accepted)";
}

TEST(Manifest, ReadsEveryColumnAndResolvesFilesFromTheManifestsFolder) {
  const auto m = parse_manifest(
      "file,subject,session,mass_kg,acc,ref,ref_kind,ref_file,channels,time_unit,fs\n"
      "nights/a.csv,S01,night 1,81.5,acc_z,ppg,ecg,../ecg/a.csv,\"x,y\",ms,250\n"
      "/data/b.flac,,,,,,,,,,\n",
      "study/manifest.csv");
  ASSERT_EQ(m.rows.size(), 2u);
  const auto& a = m.rows[0];
  EXPECT_EQ(a.line, 2u);
  EXPECT_EQ(a.file, "nights/a.csv");
  EXPECT_EQ(a.path, fs::path("study/nights/a.csv"));
  EXPECT_EQ(a.subject, "S01");
  EXPECT_EQ(a.session, "night 1");
  EXPECT_DOUBLE_EQ(*a.mass_kg, 81.5);
  EXPECT_EQ(a.acc, "acc_z");
  EXPECT_EQ(a.ref, "ppg");
  EXPECT_EQ(a.ref_kind, "ecg");
  EXPECT_EQ(a.ref_path, fs::path("ecg/a.csv"));
  EXPECT_EQ(a.channels, "x,y");
  EXPECT_EQ(a.time_unit, "ms");
  EXPECT_DOUBLE_EQ(*a.fs_hz, 250);
  const auto& b = m.rows[1];
  EXPECT_EQ(b.path, fs::path("/data/b.flac"));  // an absolute path stays where it is
  EXPECT_FALSE(b.mass_kg);
  EXPECT_FALSE(b.fs_hz);
  EXPECT_TRUE(b.ref_file.empty());
  EXPECT_TRUE(b.ref_path.empty());
  EXPECT_EQ(m.sha256.size(), 64u);
}

TEST(Manifest, AcceptsWhatSpreadsheetsSave) {
  // A byte-order mark, CRLF, semicolons, quoted cells with separators,
  // doubled quotes and a line break, spaces around cells, blank lines.
  const auto m = parse_manifest(
      "\xEF\xBB\xBF" "file;subject\r\n"
      "\"a;b.csv\";\"S \"\"one\"\"\"\r\n"
      "\r\n"
      "  c.csv  ; \"multi\nline\"\r\n"
      "d.csv;x",
      "m.csv");
  ASSERT_EQ(m.rows.size(), 3u);
  EXPECT_EQ(m.rows[0].file, "a;b.csv");
  EXPECT_EQ(m.rows[0].subject, "S \"one\"");
  EXPECT_EQ(m.rows[1].file, "c.csv");
  EXPECT_EQ(m.rows[1].line, 4u);
  EXPECT_EQ(m.rows[1].subject, "multi\nline");
  EXPECT_EQ(m.rows[2].line, 6u);  // the quoted line break counts as a line
  const auto tabs = parse_manifest("file\tsession\nx.csv\t2\n", "m.tsv");
  ASSERT_EQ(tabs.rows.size(), 1u);
  EXPECT_EQ(tabs.rows[0].session, "2");
}

TEST(Manifest, RefusesWhatAStudyCannotRunNamingTheLine) {
  EXPECT_NE(refusal("subject\ns1\n").find("study/manifest.csv line 1: found no column 'file'"), std::string::npos);
  EXPECT_NE(refusal("file,Subject\na.csv,s\n").find("column 2: found an unknown column 'Subject'"), std::string::npos);
  EXPECT_NE(refusal("file,file\na.csv,b.csv\n").find("the column 'file' twice"), std::string::npos);
  EXPECT_NE(refusal("file,\na.csv,\n").find("a column without a name"), std::string::npos);
  EXPECT_NE(refusal("file\na.csv\nb.csv\n./a.csv\n")
                .find("line 4: found the recording './a.csv' again (first at line 2)"),
            std::string::npos);
  EXPECT_NE(refusal("file\nsub/../a.csv\na.csv\n").find("again"), std::string::npos);
  EXPECT_NE(refusal("file,subject\na.csv\n").find("line 2: found 1 cells; expected 2"), std::string::npos);
  EXPECT_NE(refusal("file,subject\n,s1\n").find("line 2, column file: found an empty cell"), std::string::npos);
  EXPECT_NE(refusal("file\n\"a.csv\n").find("a quote left open"), std::string::npos);
  EXPECT_NE(refusal("file\na\"b.csv\n").find("a quote inside an unquoted cell"), std::string::npos);
  EXPECT_NE(refusal("file\n\"a\"b.csv\n").find("text after a quoted cell's closing quote"), std::string::npos);
  EXPECT_NE(refusal("file,mass_kg\na.csv,500\n").find("column mass_kg: found '500'"), std::string::npos);
  EXPECT_NE(refusal("file,mass_kg\na.csv,80kg\n").find("column mass_kg: found '80kg'"), std::string::npos);
  EXPECT_NE(refusal("file,fs\na.csv,-1\n").find("column fs: found '-1'"), std::string::npos);
  EXPECT_NE(refusal("file,fs\na.csv,nan\n").find("column fs: found 'nan'"), std::string::npos);
  EXPECT_NE(refusal("file,ref_kind\na.csv,PPG\n").find("column ref_kind: found 'PPG'"), std::string::npos);
  EXPECT_NE(refusal("file,time_unit\na.csv,min\n").find("column time_unit: found 'min'"), std::string::npos);
  EXPECT_NE(refusal("").find("an empty manifest"), std::string::npos);
  EXPECT_NE(refusal("file\n\n").find("a header and no recordings"), std::string::npos);
  EXPECT_NE(refusal(std::string("file\na\0.csv\n", 12)).find("a NUL byte"), std::string::npos);
}

}  // namespace
