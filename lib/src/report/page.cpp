#include "partface/report/page.hpp"

namespace partface::report {

std::string html_escape(const std::string& s) {
  std::string o;
  for (char c : s) {
    if (c == '<')
      o += "&lt;";
    else if (c == '>')
      o += "&gt;";
    else if (c == '&')
      o += "&amp;";
    else if (c == '"')
      o += "&quot;";
    else
      o += c;
  }
  return o;
}

void Page::heading(const std::string& t, int level) {
  md_ << std::string(static_cast<std::size_t>(level), '#') << " " << t << "\n\n";
  html_ << "<h" << level << ">" << html_escape(t) << "</h" << level << ">\n";
}

void Page::append(const Page& other) {
  md_ << other.md_.str();
  html_ << other.html_.str();
}

void Page::text(const std::string& t) {
  md_ << t << "\n\n";
  html_ << "<p>" << html_escape(t) << "</p>\n";
}

void Page::table(const std::vector<std::string>& head, const std::vector<std::vector<std::string>>& rows) {
  md_ << "|";
  for (const auto& h : head) md_ << " " << h << " |";
  md_ << "\n|";
  for (std::size_t i = 0; i < head.size(); ++i) md_ << "---|";
  md_ << "\n";
  html_ << "<table><thead><tr>";
  for (const auto& h : head) html_ << "<th>" << html_escape(h) << "</th>";
  html_ << "</tr></thead><tbody>\n";
  for (const auto& r : rows) {
    md_ << "|";
    html_ << "<tr>";
    for (const auto& c : r) {
      md_ << " " << c << " |";
      html_ << "<td>" << html_escape(c) << "</td>";
    }
    md_ << "\n";
    html_ << "</tr>\n";
  }
  md_ << "\n";
  html_ << "</tbody></table>\n";
}

void Page::image(const std::string& rel, const std::string& caption) {
  md_ << "![" << caption << "](" << rel << ")\n\n*" << caption << "*\n\n";
  html_ << "<figure><img src=\"" << html_escape(rel) << "\" alt=\"" << html_escape(caption)
        << "\"><figcaption>" << html_escape(caption) << "</figcaption></figure>\n";
}

void Page::links(const std::vector<std::string>& files) {
  std::string m = "Data: ", h = "<p class=\"data\">Data: ";
  for (std::size_t i = 0; i < files.size(); ++i) {
    m += (i ? ", " : "") + std::string("[") + files[i] + "](" + files[i] + ")";
    h += (i ? ", " : "") + std::string("<a href=\"") + html_escape(files[i]) + "\">" + html_escape(files[i]) +
         "</a>";
  }
  md_ << m << "\n\n";
  html_ << h << "</p>\n";
}

std::string Page::html(const std::string& title) const {
  return "<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\"><title>" + html_escape(title) +
         "</title>\n<style>body{font-family:sans-serif;max-width:1280px;margin:2em auto;color:#222;"
         "line-height:1.4}table{border-collapse:collapse;margin:1em 0}td,th{border:1px solid #bbb;"
         "padding:.25em .6em;text-align:left}th{background:#eee}img{max-width:100%;border:1px solid #ddd}"
         "figure{margin:1em 0}figcaption{color:#555;font-size:.9em}.data{font-size:.85em}</style></head>\n"
         "<body>\n" +
         html_.str() + "</body></html>\n";
}

}  // namespace partface::report
