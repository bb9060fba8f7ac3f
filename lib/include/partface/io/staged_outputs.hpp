#pragma once
// Outputs that appear together or not at all, so that a kill at any moment leaves either the old outputs or
// the new ones, never a mix, and no temporary file outlives the next run.
//
// Temporary names are PartFace's own: ".STEM.tmpPID_N.EXT" (files, see temporary_sibling), ".NAME.stagingPID"
// (folders) and ".partface-commit.PID.json" (journals). Only names of that form whose process PID is gone are
// ever removed.
#include <filesystem>
#include <string>
#include <vector>

namespace partface::io {

// Finishes the commits in `folder` that a killed process had started (see OutputSet), then removes stale
// temporaries of the files they name. A commit whose process still runs (or is still dying: a kill -9 takes
// a moment to end a process) is waited for, up to 10 s: it is renames only, and a reader that went ahead
// would see half the set. Throws partface::Error naming a journal it cannot read or complete.
// Returns how many it finished (the writers' first step, and `partface repair`).
int complete_interrupted_commits(const std::filesystem::path& folder);

// The journals of the interrupted commits in `folder` (processes that are gone) that rename or remove
// `name` (a file of the folder; empty: every one). Reads only: a reader refuses a file such a commit left
// half replaced, naming `partface repair`. A commit under way in a live process is waited for, up to 10 s,
// as above. A journal that cannot be read counts.
std::vector<std::filesystem::path> interrupted_commits(const std::filesystem::path& folder,
                                                       const std::string& name = "");

// Several files of one folder (a model and its tables; one model per cohort) committed as a set.
//
// Each file is written under a temporary name beside its target. commit() writes a journal (the commit point:
// the journal's rename into place is atomic), renames every file into place, removes the outputs of earlier
// runs that this run does not write, and deletes the journal. A kill before the commit point leaves the old
// outputs (and temporaries the next run removes); a kill after it is completed by
// complete_interrupted_commits, which the next build and every model reader call, so no PartFace command sees
// a mix. Without commit(), the destructor removes what was staged (a failed build leaves the earlier outputs
// as they were).
class OutputSet {
 public:
  // `folder` holds every target; it must exist. Completes interrupted commits there first.
  explicit OutputSet(std::filesystem::path folder);
  ~OutputSet();
  OutputSet(const OutputSet&) = delete;
  OutputSet& operator=(const OutputSet&) = delete;

  // A temporary path for `target` (in the folder, same extension): write it, then commit(). Throws if the
  // target is outside the folder, is a folder itself, or was staged already.
  std::filesystem::path stage(const std::filesystem::path& target);
  // Stages `text` as the content of `target` (checked write and close).
  void stage_text(const std::filesystem::path& target, const std::string& text);
  // An output of an earlier run that this run does not write: removed at commit, so no stale table stays
  // beside a new model. Ignored when it does not exist then.
  void remove_on_commit(const std::filesystem::path& target);
  // Commits the set. Throws partface::Error if a rename fails (the journal then stays, and the next run
  // finishes the commit).
  void commit();

 private:
  struct Staged {
    std::string tmp, target;  // file names inside folder_
  };
  std::filesystem::path folder_;
  std::vector<Staged> staged_;
  std::vector<std::string> removals_;
  bool committed_ = false;
};

// A folder written as a whole (the report). Work goes into a staging folder beside the target; commit() swaps
// it with the target in one atomic rename (Linux RENAME_EXCHANGE; a two-rename fallback elsewhere) and then
// removes the old content. Stale staging folders of killed runs are removed when the next one for the same
// target starts. Without commit(), the destructor removes the staging folder and the target stays as it was.
class StagedFolder {
 public:
  explicit StagedFolder(std::filesystem::path target);
  ~StagedFolder();
  StagedFolder(const StagedFolder&) = delete;
  StagedFolder& operator=(const StagedFolder&) = delete;

  // Where the new content is written.
  const std::filesystem::path& path() const { return staging_; }
  const std::filesystem::path& target() const { return target_; }
  void commit();

 private:
  std::filesystem::path target_, staging_;
  bool committed_ = false;
};

// Test hook for kill -9 tests: with PARTFACE_TEST_KILL_AFTER_RENAMES=n in the environment, a commit
// (OutputSet or StagedFolder) kills its own process with SIGKILL once it has passed its commit point and made
// n renames; with PARTFACE_TEST_PAUSE_AFTER_RENAMES=n it sleeps 0.3 s there instead (a slow commit).
void kill_point(int renames_done);

}  // namespace partface::io
