#include "partface/io/staged_outputs.hpp"

#include <fcntl.h>
#include <signal.h>
#include <stdio.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cerrno>
#include <chrono>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <nlohmann/json.hpp>
#include <optional>
#include <thread>

#include "partface/base/atomic_file.hpp"
#include "partface/base/error.hpp"
#include "partface/io/json_read.hpp"

namespace fs = std::filesystem;

namespace partface::io {
namespace {

constexpr const char* kJournalPrefix = ".partface-commit.";
constexpr int kJournalVersion = 1;

fs::path folder_of(const fs::path& p) {
  return p.parent_path().empty() ? fs::path(".") : p.parent_path();
}

// A bare file name (no folder part), as journals must hold.
bool plain_name(const std::string& n) {
  return !n.empty() && n != "." && n != ".." && n.find('/') == std::string::npos;
}

void complete_journal(const fs::path& folder, const fs::path& journal) {
  nlohmann::json j;
  try {
    j = nlohmann::json::parse(read_text(journal));
    try {
      json_format_version(j, "partface-commit", "commit journal", kJournalVersion, kJournalVersion);
    } catch (const Error& e) {
      throw file_error(journal.string(), e.what());
    }
  } catch (const nlohmann::json::exception& e) {
    throw file_error(journal.string(),
                     std::string("interrupted commit journal cannot be read (") + e.what() + ")");
  }
  std::vector<std::string> targets;
  try {
    for (const auto& r : j.at("renames")) {
      const std::string tmp = r.at(0), target = r.at(1);
      if (!plain_name(tmp) || !plain_name(target))
        throw file_error(journal.string(), "commit journal names a file outside its folder");
      std::error_code ec;
      if (fs::exists(folder / tmp, ec)) {
        fs::rename(folder / tmp, folder / target, ec);
        if (ec)
          throw file_error((folder / target).string(),
                           "cannot finish an interrupted commit (" + ec.message() + ")");
      }
      targets.push_back(target);
    }
    for (const auto& r : j.at("removes")) {
      const std::string target = r;
      if (!plain_name(target))
        throw file_error(journal.string(), "commit journal names a file outside its folder");
      std::error_code ec;
      if (fs::is_regular_file(folder / target, ec)) fs::remove(folder / target, ec);
    }
  } catch (const nlohmann::json::exception& e) {
    throw file_error(journal.string(),
                     std::string("interrupted commit journal is malformed (") + e.what() + ")");
  }
  std::error_code ec;
  fs::remove(journal, ec);
  for (const auto& t : targets) remove_stale_temporaries(folder / t);
}

}  // namespace

void kill_point(int renames_done) {
  const char* v = std::getenv("PARTFACE_TEST_KILL_AFTER_RENAMES");
  if (v && *v && std::atoi(v) == renames_done) ::kill(::getpid(), SIGKILL);
  const char* p = std::getenv("PARTFACE_TEST_PAUSE_AFTER_RENAMES");
  if (p && *p && std::atoi(p) == renames_done) std::this_thread::sleep_for(std::chrono::milliseconds(300));
}

namespace {

// The committed journals of processes that are gone, and the uncommitted ones (never committed: the old
// outputs stand), once no live process is inside its commit (or after 10 s).
void scan_journals(const fs::path& folder, std::vector<fs::path>& journals, std::vector<fs::path>& stale) {
  std::error_code ec;
  const auto give_up = std::chrono::steady_clock::now() + std::chrono::seconds(10);
  for (;;) {
    journals.clear();
    stale.clear();
    bool in_progress = false;  // another live process's committed journal: its renames are under way
    for (fs::directory_iterator it(folder, ec), end; !ec && it != end; it.increment(ec)) {
      const std::string name = it->path().filename().string();
      if (const auto pid = temporary_owner(name, kJournalPrefix, ".json")) {
        if (!process_running(*pid))
          journals.push_back(it->path());
        else if (*pid != static_cast<long>(::getpid()))
          in_progress = true;
      } else if (const auto p = temporary_owner(name, kJournalPrefix, ".tmp"); p && !process_running(*p)) {
        stale.push_back(it->path());
      }
    }
    if (!in_progress || std::chrono::steady_clock::now() >= give_up) break;
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
  }
  std::sort(journals.begin(), journals.end());
}

// Whether a journal renames or removes `name` (a journal that cannot be read: yes).
bool journal_names(const fs::path& journal, const std::string& name) {
  try {
    const auto j = nlohmann::json::parse(read_text(journal));
    for (const auto& r : j.at("renames"))
      if (r.at(1).get<std::string>() == name) return true;
    for (const auto& r : j.at("removes"))
      if (r.get<std::string>() == name) return true;
    return false;
  } catch (const std::exception&) {
    return true;
  }
}

}  // namespace

int complete_interrupted_commits(const fs::path& folder) {
  std::vector<fs::path> journals, stale;
  scan_journals(folder, journals, stale);
  std::error_code ec;
  for (const auto& s : stale) fs::remove(s, ec);
  for (const auto& j : journals) complete_journal(folder, j);
  return static_cast<int>(journals.size());
}

std::vector<fs::path> interrupted_commits(const fs::path& folder, const std::string& name) {
  std::vector<fs::path> journals, stale, out;
  scan_journals(folder, journals, stale);
  for (const auto& j : journals)
    if (name.empty() || journal_names(j, name)) out.push_back(j);
  return out;
}

OutputSet::OutputSet(fs::path folder) : folder_(std::move(folder)) {
  if (folder_.empty()) folder_ = ".";
  std::error_code ec;
  if (!fs::is_directory(folder_, ec))
    throw file_error(folder_.string(), "cannot write: the folder does not exist");
  complete_interrupted_commits(folder_);
}

OutputSet::~OutputSet() {
  if (committed_) return;
  std::error_code ec;
  for (const auto& s : staged_) fs::remove(folder_ / s.tmp, ec);
}

fs::path OutputSet::stage(const fs::path& target) {
  std::error_code ec;
  if (fs::weakly_canonical(fs::absolute(folder_of(target)), ec) !=
      fs::weakly_canonical(fs::absolute(folder_), ec))
    throw file_error(target.string(), "is not in the output folder " + folder_.string());
  if (fs::is_directory(target, ec)) throw file_error(target.string(), "cannot write: it is a folder");
  const std::string name = target.filename().string();
  for (const auto& s : staged_)
    if (s.target == name) throw file_error(target.string(), "staged twice");
  remove_stale_temporaries(target);
  const fs::path tmp = temporary_sibling(folder_ / name);
  staged_.push_back({tmp.filename().string(), name});
  return tmp;
}

void OutputSet::stage_text(const fs::path& target, const std::string& text) {
  const fs::path tmp = stage(target);
  std::ofstream out(tmp, std::ios::binary);
  if (!out) throw file_error(target.string(), "cannot open for writing");
  out << text;
  out.close();
  if (!out) throw file_error(target.string(), "write failed (disk full?)");
}

void OutputSet::remove_on_commit(const fs::path& target) {
  remove_stale_temporaries(folder_ / target.filename());  // a killed run may have staged it
  removals_.push_back(target.filename().string());
}

void OutputSet::commit() {
  if (committed_) return;
  nlohmann::json j;
  j["format"] = "partface-commit";
  j["version"] = kJournalVersion;
  j["renames"] = nlohmann::json::array();
  for (const auto& s : staged_) j["renames"].push_back({s.tmp, s.target});
  j["removes"] = removals_;
  const std::string pid = std::to_string(::getpid());
  const fs::path journal = folder_ / (kJournalPrefix + pid + ".json");
  const fs::path journal_tmp = folder_ / (kJournalPrefix + pid + ".tmp");
  {
    std::ofstream out(journal_tmp, std::ios::binary);
    out << j.dump() << "\n";
    out.close();
    std::error_code ec;
    if (!out) {
      fs::remove(journal_tmp, ec);
      throw file_error(journal.string(), "cannot write the commit journal (disk full?)");
    }
    fs::rename(journal_tmp, journal, ec);  // the commit point
    if (ec) {
      fs::remove(journal_tmp, ec);
      throw file_error(journal.string(), "cannot write the commit journal (" + ec.message() + ")");
    }
  }
  committed_ = true;  // from here on the set is new: the journal finishes it if we die
  kill_point(0);
  int done = 0;
  for (const auto& s : staged_) {
    std::error_code ec;
    fs::rename(folder_ / s.tmp, folder_ / s.target, ec);
    if (ec)
      throw file_error((folder_ / s.target).string(),
                       "cannot write (" + ec.message() + "); the next run finishes this commit");
    kill_point(++done);
  }
  std::error_code ec;
  for (const auto& r : removals_)
    if (fs::is_regular_file(folder_ / r, ec)) fs::remove(folder_ / r, ec);
  fs::remove(journal, ec);
}

namespace {

// Stale staging folders of `target` (".NAME.stagingPID_N") and, from the two-rename fallback,
// ".NAME.oldPID_N": an old folder whose target is missing is put back (that run died between its two
// renames).
void clean_staging(const fs::path& target) {
  const fs::path dir = folder_of(target);
  const std::string base = "." + target.filename().string();
  std::error_code ec;
  std::vector<fs::path> stale, old;
  for (fs::directory_iterator it(dir, ec), end; !ec && it != end; it.increment(ec)) {
    const std::string name = it->path().filename().string();
    if (!it->is_directory()) continue;
    if (const auto pid = temporary_owner(name, base + ".staging", ""); pid && !process_running(*pid))
      stale.push_back(it->path());
    else if (const auto p = temporary_owner(name, base + ".old", ""); p && !process_running(*p))
      old.push_back(it->path());
  }
  for (const auto& o : old) {
    if (!fs::exists(target, ec))
      fs::rename(o, target, ec);
    else
      stale.push_back(o);
  }
  for (const auto& s : stale) fs::remove_all(s, ec);
}

fs::path numbered_sibling(const fs::path& target, const std::string& kind) {
  static std::atomic<unsigned> counter{0};
  return folder_of(target) / ("." + target.filename().string() + kind + std::to_string(::getpid()) + "_" +
                              std::to_string(counter++));
}

}  // namespace

StagedFolder::StagedFolder(fs::path target) : target_(std::move(target)) {
  if (target_.filename().empty()) target_ = target_.parent_path();  // "out/report/" -> "out/report"
  std::error_code ec;
  if (fs::exists(target_, ec) && !fs::is_directory(target_, ec))
    throw file_error(target_.string(), "exists and is not a folder");
  const fs::path dir = folder_of(target_);
  fs::create_directories(dir, ec);
  if (!fs::is_directory(dir, ec)) throw file_error(dir.string(), "cannot create output folder");
  if (::access(dir.c_str(), W_OK) != 0) throw file_error(dir.string(), "output folder is not writable");
  clean_staging(target_);
  staging_ = numbered_sibling(target_, ".staging");
  fs::create_directory(staging_, ec);
  if (ec) throw file_error(staging_.string(), "cannot create the staging folder (" + ec.message() + ")");
}

StagedFolder::~StagedFolder() {
  std::error_code ec;
  if (!committed_) fs::remove_all(staging_, ec);
}

void StagedFolder::commit() {
  if (committed_) return;
  std::error_code ec;
  if (!fs::exists(target_, ec)) {
    fs::rename(staging_, target_, ec);
    if (ec) throw file_error(target_.string(), "cannot write (" + ec.message() + ")");
    committed_ = true;
    kill_point(1);
    return;
  }
  if (::renameat2(AT_FDCWD, staging_.c_str(), AT_FDCWD, target_.c_str(), RENAME_EXCHANGE) == 0) {
    committed_ = true;  // target_ is new, staging_ holds the old content
    kill_point(1);
    fs::remove_all(staging_, ec);
    return;
  }
  if (errno != EINVAL && errno != ENOSYS && errno != ENOTSUP)
    throw file_error(target_.string(), std::string("cannot replace (") + std::strerror(errno) + ")");
  // No atomic exchange on this file system: move the old one aside, the new one in, the old one away. A kill
  // between the two renames leaves the old folder aside, and the next run puts it back (clean_staging).
  const fs::path old = numbered_sibling(target_, ".old");
  fs::rename(target_, old, ec);
  if (ec) throw file_error(target_.string(), "cannot replace (" + ec.message() + ")");
  fs::rename(staging_, target_, ec);
  if (ec) {
    std::error_code back;
    fs::rename(old, target_, back);
    throw file_error(target_.string(), "cannot replace (" + ec.message() + ")");
  }
  committed_ = true;
  kill_point(1);
  fs::remove_all(old, ec);
}

}  // namespace partface::io
