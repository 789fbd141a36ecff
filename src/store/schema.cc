#include "store/schema.h"

#include <array>

#include <fmt/format.h>

#include "forceverify/store.h"

namespace forceverify::store {
namespace {

// v1: the first schema. Persisted enums are stored by name.
constexpr std::string_view kV1 = R"sql(
CREATE TABLE tasks(
  id INTEGER PRIMARY KEY,
  name TEXT NOT NULL UNIQUE,
  feature_params TEXT NOT NULL,
  created_unix_ms INTEGER NOT NULL
);
CREATE TABLE trials(
  id INTEGER PRIMARY KEY,
  task_id INTEGER NOT NULL REFERENCES tasks(id),
  seq INTEGER NOT NULL,
  trace_id TEXT NOT NULL,
  sample_rate_hz REAL NOT NULL,
  start_time_s REAL NOT NULL,
  num_samples INTEGER NOT NULL,
  feature_params TEXT NOT NULL,
  verdict TEXT CHECK (verdict IN ('negative', 'positive', 'uncertain')),
  positive_votes INTEGER,
  k INTEGER,
  base_size INTEGER,
  reason TEXT,
  created_unix_ms INTEGER NOT NULL,
  UNIQUE(task_id, seq)
);
CREATE TABLE channels(
  trial_id INTEGER NOT NULL REFERENCES trials(id),
  position INTEGER NOT NULL,
  name TEXT NOT NULL,
  samples BLOB NOT NULL,
  PRIMARY KEY(trial_id, position)
) WITHOUT ROWID;
CREATE TABLE labels(
  trial_id INTEGER PRIMARY KEY REFERENCES trials(id),
  label TEXT NOT NULL CHECK (label IN ('negative', 'positive')),
  source TEXT NOT NULL,
  time_unix_ms INTEGER NOT NULL,
  note TEXT NOT NULL DEFAULT ''
);
CREATE TABLE label_audit(
  id INTEGER PRIMARY KEY,
  trial_id INTEGER NOT NULL REFERENCES trials(id),
  old_label TEXT,
  new_label TEXT NOT NULL,
  source TEXT NOT NULL,
  time_unix_ms INTEGER NOT NULL,
  note TEXT NOT NULL DEFAULT ''
);
CREATE TRIGGER label_audit_no_update BEFORE UPDATE ON label_audit
BEGIN SELECT RAISE(ABORT, 'label_audit is append-only'); END;
CREATE TRIGGER label_audit_no_delete BEFORE DELETE ON label_audit
BEGIN SELECT RAISE(ABORT, 'label_audit is append-only'); END;
)sql";

// v2: ground truth of simulated / audited trials (metrics survive a restart), and an index
// so a trial's label history is not a scan of the whole audit table.
constexpr std::string_view kV2 = R"sql(
ALTER TABLE trials ADD COLUMN truth TEXT CHECK (truth IN ('negative', 'positive'));
CREATE INDEX label_audit_by_trial ON label_audit(trial_id, id);
)sql";

constexpr std::array<Migration, 2> kMigrations = {{
    {1, "initial schema: tasks, trials, channels, labels, label_audit", kV1},
    {2, "trials.truth; index label_audit(trial_id)", kV2},
}};
static_assert(kMigrations.back().version == kStoreSchemaVersion);

}  // namespace

std::span<const Migration> Migrations() { return kMigrations; }

Status Migrate(Connection& c, int from_version, int to_version) {
  if (to_version < from_version || to_version > kStoreSchemaVersion) {
    return InvalidArgument(fmt::format("{}: cannot migrate schema v{} to v{} (known: v1..v{})",
                                       c.path(), from_version, to_version, kStoreSchemaVersion));
  }
  for (const Migration& m : kMigrations) {
    if (m.version <= from_version || m.version > to_version) continue;
    if (auto s = c.Exec(m.sql); !s) {
      return MakeError(s.error().code, fmt::format("migration to v{} ({}): {}", m.version,
                                                   m.description, s.error().message));
    }
  }
  if (auto s = c.Exec(fmt::format("PRAGMA application_id = {}; PRAGMA user_version = {};",
                                  kStoreApplicationId, to_version));
      !s) {
    return s;
  }
  return {};
}

}  // namespace forceverify::store
