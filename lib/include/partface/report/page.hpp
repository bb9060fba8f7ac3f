#pragma once
// A report page (or one section of it), written as Markdown and as HTML from the same calls (headings,
// paragraphs, tables, images, data links). Text is escaped for HTML; Markdown receives it as written.
#include <sstream>
#include <string>
#include <vector>

namespace partface::report {

class Page {
 public:
  void heading(const std::string& text, int level = 2);
  void text(const std::string& text);
  void table(const std::vector<std::string>& head, const std::vector<std::vector<std::string>>& rows);
  void image(const std::string& relative_path, const std::string& caption);
  void links(const std::vector<std::string>& relative_paths);  // "Data: a.csv, b.vtp"
  // Another page's sections after this page's (a report writes sections out of page order).
  void append(const Page& other);

  std::string markdown() const { return md_.str(); }
  std::string html(const std::string& title) const;  // a whole document with its style sheet

 private:
  std::ostringstream md_, html_;
};

std::string html_escape(const std::string& text);

}  // namespace partface::report
