// The PostgreSQL store's Coordination (coordination.h): leases in the table
// population_leases and changes through LISTEN/NOTIFY on evo_changes
// (migrations/postgresql/0002_leases.sql).
//
// Every lease change is a write request of the store's writer thread, so it
// runs under the writer lock: claims, renewals and the fence checks of the
// engine's writes are serialised with every other write (pg_store.h). Lease
// times are the database server's clock. Changes come on a connection of
// their own, opened on the first WaitForChanges and again after a loss.
#ifndef EVO_SERVER_STORAGE_PG_COORDINATION_H_
#define EVO_SERVER_STORAGE_PG_COORDINATION_H_

#include <functional>
#include <memory>
#include <string>

#include "absl/functional/function_ref.h"
#include "absl/status/status.h"
#include "absl/time/time.h"
#include "server/storage/coordination.h"
#include "server/storage/pg_db.h"

namespace evo::storage::internal {

// Runs `work` as one write request of the store (PgWriter::Submit).
using PgWrite =
    std::function<absl::Status(absl::FunctionRef<absl::Status(PgConnection&)>)>;

// `name` non-empty; `lease_time` positive. `write` must outlive the result.
std::unique_ptr<Coordination> NewPgCoordination(std::string conninfo,
                                                std::string name,
                                                absl::Duration lease_time,
                                                PgWrite write);

// The fence of the engine's writes (coordination.h), inside a write
// transaction: OK when the transaction is not a shared coordinator's
// (db.coordinator() empty) or every population named holds our lease;
// ABORTED naming the first that does not.
absl::Status CheckLeaseOf(PgConnection& db, int64_t population_id);
absl::Status CheckLeaseOfGenomes(PgConnection& db,
                                 const std::vector<int64_t>& genome_ids);

}  // namespace evo::storage::internal

#endif  // EVO_SERVER_STORAGE_PG_COORDINATION_H_
