#include "bench/report.h"

#include <glog/logging.h>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_join.h"
#include "common/fs.h"
#include "common/status.h"

namespace ibr {

Table::Table(std::vector<std::string> header, std::vector<Align> align)
    : header_(std::move(header)), align_(std::move(align)) {
  if (align_.empty()) align_.assign(header_.size(), Align::kLeft);
  CHECK_EQ(align_.size(), header_.size());
}

void Table::AddRow(std::vector<std::string> cells) {
  CHECK_EQ(cells.size(), header_.size());
  rows_.push_back(std::move(cells));
}

std::string Table::Markdown() const {
  const auto line = [](const std::vector<std::string>& cells) {
    std::string text = "|";
    for (const std::string& cell : cells)
      absl::StrAppend(&text, cell.empty() ? "" : " ", cell, " |");
    return text + "\n";
  };
  std::string md = line(header_) + "|";
  for (Align align : align_) md += align == Align::kRight ? "---:|" : "---|";
  md += "\n";
  for (const std::vector<std::string>& row : rows_) md += line(row);
  return md;
}

std::string Table::Csv() const {
  std::string csv = absl::StrJoin(header_, ",") + "\n";
  for (const std::vector<std::string>& row : rows_) csv += absl::StrJoin(row, ",") + "\n";
  return csv;
}

absl::Status WriteReportFiles(const std::filesystem::path& dir,
                              const std::vector<std::pair<std::string, std::string>>& files) {
  for (const auto& [name, contents] : files) {
    IBR_RETURN_IF_ERROR(WriteFileAtomic(dir / name, contents));
  }
  return absl::OkStatus();
}

}  // namespace ibr
