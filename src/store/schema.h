// The store's schema as an ordered list of migrations (private to src/store; tests use it to
// build stores of every earlier version). Migration i takes PRAGMA user_version from
// i.version - 1 to i.version; version 1 creates the schema from nothing. Never edit a
// released migration: append a new one and bump kStoreSchemaVersion.
#pragma once

#include <span>
#include <string_view>

#include "forceverify/status.h"
#include "store/sqlite.h"

namespace forceverify::store {

struct Migration {
  int version;                  // user_version after it ran
  std::string_view description;
  std::string_view sql;
};

std::span<const Migration> Migrations();

// Applies the migrations after `from_version` up to `to_version` (inclusive), each in the
// caller's open transaction, and sets user_version and application_id. InvalidArgument
// when to_version is not a known version.
Status Migrate(Connection& c, int from_version, int to_version);

}  // namespace forceverify::store
