#include "partface/io/manifest.hpp"
#include "partface/io/units.hpp"

#include <algorithm>
#include <cctype>
#include <set>
#include <sstream>

#include "partface/base/atomic_file.hpp"
#include "partface/base/error.hpp"
#include "partface/io/csv.hpp"

namespace fs = std::filesystem;

namespace partface::io {

double Manifest::mesh_to_mm(const mesh::Vertices& V, const std::filesystem::path& file) const {
  return to_mm > 0 ? to_mm : detect_head_unit(V, file.string());
}
namespace {}  // namespace

const char* split_name(Split s) {
  return s == Split::train ? "train" : "validation";
}

std::vector<std::string> Manifest::cohorts() const {
  std::vector<std::string> out;
  for (const auto& e : entries)
    if (std::find(out.begin(), out.end(), e.cohort) == out.end()) out.push_back(e.cohort);
  return out;
}

std::map<std::string, std::map<std::string, int>> Manifest::counts() const {
  std::map<std::string, std::map<std::string, int>> c;
  for (const auto& e : entries) c[e.cohort][split_name(e.split)]++;
  return c;
}

Manifest read_manifest(const fs::path& file) {
  const std::string text = read_text(file);
  const std::string src = file.string();
  if (trim(text).empty()) throw file_error(src, "empty manifest");
  Manifest m;
  m.path = file;
  const fs::path base = file.parent_path();
  std::istringstream in(text);
  std::string line;
  int lineno = 0;
  bool version_seen = false, header_seen = false;
  std::set<std::string> seen_files;
  auto err = [&](const std::string& what) { return Error(src + ":" + std::to_string(lineno) + ": " + what); };
  while (std::getline(in, line)) {
    ++lineno;
    if (lineno == 1 && line.rfind("\xEF\xBB\xBF", 0) == 0)
      line = line.substr(3);  // a UTF-8 BOM (spreadsheets)
    line = trim(line);
    if (line.empty()) continue;
    if (line[0] == '#') {
      const std::string body = trim(line.substr(1));
      if (lineno == 1 || !version_seen) {
        if (body.rfind("partface-manifest", 0) == 0) {
          const std::string v = trim(body.substr(std::string("partface-manifest").size()));
          if (v != std::to_string(kManifestFormatVersion)) {
            throw err("unsupported manifest version '" + v + "' (this build reads " +
                      std::to_string(kManifestFormatVersion) + ")");
          }
          version_seen = true;
          continue;
        }
      }
      if (body.rfind("unit:", 0) == 0) {
        m.unit = trim(body.substr(5));
        if (m.unit == "mm")
          m.to_mm = 1.0;
        else if (m.unit == "cm")
          m.to_mm = 10.0;
        else if (m.unit == "m")
          m.to_mm = 1000.0;
        else if (m.unit == "auto")
          m.to_mm = 0.0;  // per mesh, from its size (io::head_unit_to_mm)
        else
          throw err("unknown unit '" + m.unit + "' (use mm, cm, m or auto)");
      }
      continue;
    }
    if (!version_seen)
      throw file_error(src, "not a PartFace manifest (first line must be '# partface-manifest 1')");
    const auto fields = split_csv(line);
    if (!header_seen) {
      if (fields != std::vector<std::string>{"file", "cohort", "split"}) {
        throw err("header must be 'file,cohort,split'");
      }
      header_seen = true;
      continue;
    }
    if (fields.size() != 3)
      throw err("expected 3 fields (file,cohort,split), got " + std::to_string(fields.size()));
    if (fields[0].empty()) throw err("empty file name");
    if (fields[1].empty()) throw err("empty cohort");
    // Cohort names become parts of output file names (model.<cohort>.h5).
    for (const char ch : fields[1])
      if (!std::isalnum(static_cast<unsigned char>(ch)) && ch != '_' && ch != '-')
        throw err("cohort '" + fields[1] +
                  "' may use only letters, digits, '_' and '-' (it names output files)");
    ManifestEntry e;
    e.file = fs::path(fields[0]).is_absolute() ? fs::path(fields[0]) : base / fields[0];
    e.cohort = fields[1];
    if (fields[2] == "train")
      e.split = Split::train;
    else if (fields[2] == "validation")
      e.split = Split::validation;
    else
      throw err("unknown split '" + fields[2] + "' (use train or validation)");
    e.line = lineno;
    std::error_code ec;  // a path the OS refuses (e.g. a name too long) is compared as written
    const fs::path canonical = fs::weakly_canonical(e.file, ec);
    const std::string key = (ec ? e.file.lexically_normal() : canonical).string();
    if (!seen_files.insert(key).second) throw err("duplicate entry '" + fields[0] + "'");
    m.entries.push_back(std::move(e));
  }
  if (!version_seen)
    throw file_error(src, "not a PartFace manifest (first line must be '# partface-manifest 1')");
  if (m.entries.empty()) throw file_error(src, "manifest lists no meshes");
  return m;
}

void require_model_splits(const Manifest& m, int min_train) {
  for (const auto& [cohort, c] : m.counts()) {
    const int train = c.count("train") ? c.at("train") : 0;
    const int val = c.count("validation") ? c.at("validation") : 0;
    if (val == 0) throw file_error(m.path.string(), "cohort '" + cohort + "' has no validation faces");
    if (train < min_train) {
      throw file_error(m.path.string(), "cohort '" + cohort + "' has " + std::to_string(train) +
                                            " train faces, fewer than the " + std::to_string(min_train) +
                                            " needed");
    }
  }
}

void write_manifest(const fs::path& file, const Manifest& m) {
  std::ostringstream out;
  out << "# partface-manifest " << kManifestFormatVersion << "\n# unit: " << m.unit
      << "\nfile,cohort,split\n";
  const fs::path base = file.parent_path().empty() ? fs::path(".") : file.parent_path();
  for (const auto& e : m.entries) {
    std::error_code ec;
    fs::path rel = fs::relative(e.file, base, ec);
    if (ec || rel.empty()) rel = e.file;
    out << rel.generic_string() << "," << e.cohort << "," << split_name(e.split) << "\n";
  }
  write_text_atomically(file, out.str());
}

}  // namespace partface::io
