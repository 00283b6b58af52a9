#ifndef IBR_BENCH_REPORT_H_
#define IBR_BENCH_REPORT_H_

// What every benchmark's report is made of: tables, written as markdown (for
// summary.md) and as CSV (for the files other tools read), and the report's
// files, written into its directory.
//
//   Table table({"policy", "2x", "4x"});
//   table.AddRow({"fifo", "145", "137"});
//   md += table.Markdown();  // | policy | 2x | 4x |\n|---|---|---|\n| fifo | 145 | 137 |\n
//   csv = table.Csv();       // policy,2x,4x\nfifo,145,137\n

#include <filesystem>
#include <string>
#include <utility>
#include <vector>

#include "absl/status/status.h"

namespace ibr {

// A table of cells already formatted: a header and rows of its width.
class Table {
 public:
  enum class Align { kLeft, kRight };  // of a markdown column ("---" or "---:")

  // Every column aligned left, or as `align` says (one per column).
  explicit Table(std::vector<std::string> header, std::vector<Align> align = {});

  // A row as wide as the header (checked).
  void AddRow(std::vector<std::string> cells);

  // "| a | b |", then the separator row, then a line per row; an empty cell
  // is "| |".
  std::string Markdown() const;
  // "a,b", then a line per row; cells are written as they are (no quoting).
  std::string Csv() const;

  size_t rows() const { return rows_.size(); }

 private:
  std::vector<std::string> header_;
  std::vector<Align> align_;
  std::vector<std::vector<std::string>> rows_;
};

// Writes each (file name, contents) into `dir` atomically, in the order given.
absl::Status WriteReportFiles(const std::filesystem::path& dir,
                              const std::vector<std::pair<std::string, std::string>>& files);

}  // namespace ibr

#endif  // IBR_BENCH_REPORT_H_
