#include "server/storage/pg_db.h"

#include <libpq-fe.h>
#include <poll.h>

#include <bit>
#include <cerrno>
#include <cstdlib>
#include <cstring>
#include <optional>
#include <utility>

#include "absl/strings/cord.h"
#include "absl/strings/match.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/strip.h"

namespace evo::storage::internal {
namespace {

// Type OIDs (PostgreSQL's pg_type.dat; stable since forever).
constexpr unsigned int kBoolOid = 16;
constexpr unsigned int kByteaOid = 17;
constexpr unsigned int kInt8Oid = 20;
constexpr unsigned int kInt2Oid = 21;
constexpr unsigned int kInt4Oid = 23;
constexpr unsigned int kTextOid = 25;
constexpr unsigned int kFloat8Oid = 701;
constexpr unsigned int kByteaArrayOid = 1001;
constexpr unsigned int kTextArrayOid = 1009;
constexpr unsigned int kInt8ArrayOid = 1016;
constexpr unsigned int kFloat8ArrayOid = 1022;

// The status payload that carries a failure's SQLSTATE.
constexpr char kSqlStateUrl[] = "type.evo/postgresql.sqlstate";
// SQLSTATE class 08 is connection exceptions; this one is what the store
// reports when libpq finds the connection gone.
constexpr char kConnectionFailure[] = "08006";

// Network byte order (big-endian), as PostgreSQL's binary formats use.
std::string BigEndian(uint64_t bits, int bytes) {
  std::string out(static_cast<size_t>(bytes), '\0');
  for (int i = 0; i < bytes; ++i) {
    out[static_cast<size_t>(i)] =
        static_cast<char>((bits >> (8 * (bytes - 1 - i))) & 0xff);
  }
  return out;
}

uint64_t FromBigEndian(const char* data, int bytes) {
  uint64_t bits = 0;
  for (int i = 0; i < bytes; ++i) {
    bits = (bits << 8) | static_cast<unsigned char>(data[i]);
  }
  return bits;
}

absl::Status WithSqlState(absl::Status status, absl::string_view state) {
  status.SetPayload(kSqlStateUrl, absl::Cord(state));
  return status;
}

std::string SqlStateOf(const absl::Status& status) {
  const auto state = status.GetPayload(kSqlStateUrl);
  return state.has_value() ? std::string(*state) : std::string();
}

}  // namespace

PgParams& PgParams::Add(unsigned int type, std::string bytes, bool null) {
  types_.push_back(type);
  values_.push_back(std::move(bytes));
  nulls_.push_back(null);
  return *this;
}

PgParams& PgParams::Int(int64_t value) {
  return Add(kInt8Oid, BigEndian(static_cast<uint64_t>(value), 8));
}

PgParams& PgParams::Double(double value) {
  return Add(kFloat8Oid, BigEndian(std::bit_cast<uint64_t>(value), 8));
}

PgParams& PgParams::Text(absl::string_view value) {
  return Add(kTextOid, std::string(value));
}

PgParams& PgParams::Bytes(absl::string_view value) {
  return Add(kByteaOid, std::string(value));
}

PgParams& PgParams::Bool(bool value) {
  return Add(kBoolOid, std::string(1, value ? '\1' : '\0'));
}

// The binary array format: dimensions, a has-nulls flag, the element type,
// then each dimension's size and lower bound, then each element's length (-1
// for NULL) and bytes. An empty array has no dimensions.
PgParams& PgParams::AddArray(
    unsigned int array_type, unsigned int element,
    const std::vector<std::optional<std::string>>& elements) {
  bool nulls = false;
  for (const auto& e : elements) nulls = nulls || !e.has_value();
  std::string out;
  out += BigEndian(elements.empty() ? 0 : 1, 4);
  out += BigEndian(nulls ? 1 : 0, 4);
  out += BigEndian(element, 4);
  if (!elements.empty()) {
    out += BigEndian(elements.size(), 4);
    out += BigEndian(1, 4);
    for (const auto& e : elements) {
      if (!e.has_value()) {
        out += BigEndian(0xffffffffu, 4);  // -1: NULL
        continue;
      }
      out += BigEndian(e->size(), 4);
      out += *e;
    }
  }
  return Add(array_type, std::move(out));
}

PgParams& PgParams::IntArray(const std::vector<int64_t>& values) {
  std::vector<std::optional<std::string>> elements;
  for (const int64_t v : values) {
    elements.emplace_back(BigEndian(static_cast<uint64_t>(v), 8));
  }
  return AddArray(kInt8ArrayOid, kInt8Oid, elements);
}

PgParams& PgParams::NullableIntArray(
    const std::vector<std::optional<int64_t>>& values) {
  std::vector<std::optional<std::string>> elements;
  for (const auto& v : values) {
    if (v.has_value()) {
      elements.emplace_back(BigEndian(static_cast<uint64_t>(*v), 8));
    } else {
      elements.emplace_back(std::nullopt);
    }
  }
  return AddArray(kInt8ArrayOid, kInt8Oid, elements);
}

PgParams& PgParams::DoubleArray(
    const std::vector<std::optional<double>>& values) {
  std::vector<std::optional<std::string>> elements;
  for (const auto& v : values) {
    if (v.has_value()) {
      elements.emplace_back(BigEndian(std::bit_cast<uint64_t>(*v), 8));
    } else {
      elements.emplace_back(std::nullopt);
    }
  }
  return AddArray(kFloat8ArrayOid, kFloat8Oid, elements);
}

PgParams& PgParams::BytesArray(const std::vector<std::string>& values) {
  std::vector<std::optional<std::string>> elements(values.begin(),
                                                   values.end());
  return AddArray(kByteaArrayOid, kByteaOid, elements);
}

PgParams& PgParams::TextArray(const std::vector<std::string>& values) {
  std::vector<std::optional<std::string>> elements(values.begin(),
                                                   values.end());
  return AddArray(kTextArrayOid, kTextOid, elements);
}

PgParams& PgParams::NullDouble() { return Add(kFloat8Oid, "", true); }
PgParams& PgParams::NullInt() { return Add(kInt8Oid, "", true); }

PgResult::PgResult(pg_result* result) : result_(result) {}
PgResult::PgResult(PgResult&& other) noexcept
    : result_(std::exchange(other.result_, nullptr)) {}
PgResult& PgResult::operator=(PgResult&& other) noexcept {
  if (this != &other) {
    if (result_ != nullptr) PQclear(result_);
    result_ = std::exchange(other.result_, nullptr);
  }
  return *this;
}
PgResult::~PgResult() {
  if (result_ != nullptr) PQclear(result_);
}

int PgResult::rows() const { return PQntuples(result_); }

int64_t PgResult::affected() const {
  const char* tuples = PQcmdTuples(result_);
  return tuples == nullptr || *tuples == '\0' ? 0 : std::atoll(tuples);
}

bool PgResult::IsNull(int row, int column) const {
  return PQgetisnull(result_, row, column) != 0;
}

int64_t PgResult::Int(int row, int column) const {
  if (IsNull(row, column)) return 0;
  const char* data = PQgetvalue(result_, row, column);
  switch (PQftype(result_, column)) {
    case kInt2Oid:
      return static_cast<int16_t>(FromBigEndian(data, 2));
    case kInt4Oid:
      return static_cast<int32_t>(FromBigEndian(data, 4));
    case kBoolOid:
      return data[0] != 0 ? 1 : 0;
    default:
      return static_cast<int64_t>(FromBigEndian(data, 8));
  }
}

double PgResult::Double(int row, int column) const {
  if (IsNull(row, column)) return 0;
  return std::bit_cast<double>(
      FromBigEndian(PQgetvalue(result_, row, column), 8));
}

bool PgResult::Bool(int row, int column) const {
  return !IsNull(row, column) && PQgetvalue(result_, row, column)[0] != 0;
}

std::string PgResult::Text(int row, int column) const {
  if (IsNull(row, column)) return std::string();
  return std::string(PQgetvalue(result_, row, column),
                     static_cast<size_t>(PQgetlength(result_, row, column)));
}

std::vector<int64_t> PgResult::IntArray(int row, int column) const {
  std::vector<int64_t> values;
  if (IsNull(row, column)) return values;
  const char* data = PQgetvalue(result_, row, column);
  const int length = PQgetlength(result_, row, column);
  if (length < 12 || FromBigEndian(data, 4) == 0) return values;
  // One dimension: its size at byte 12, its lower bound at 16, then elements.
  const int64_t size = static_cast<int32_t>(FromBigEndian(data + 12, 4));
  const char* element = data + 20;
  for (int64_t i = 0; i < size && element + 12 <= data + length; ++i) {
    values.push_back(static_cast<int64_t>(FromBigEndian(element + 4, 8)));
    element += 12;
  }
  return values;
}

absl::StatusOr<std::unique_ptr<PgConnection>> PgConnection::Open(
    const std::string& conninfo) {
  pg_conn* conn = PQconnectdb(conninfo.c_str());
  if (conn == nullptr) {
    return absl::ResourceExhaustedError("postgresql: out of memory");
  }
  if (PQstatus(conn) != CONNECTION_OK) {
    const std::string message(
        absl::StripTrailingAsciiWhitespace(PQerrorMessage(conn)));
    PQfinish(conn);
    return WithSqlState(absl::UnavailableError(absl::StrCat(
                            "postgresql: cannot connect: ", message)),
                        kConnectionFailure);
  }
  auto connection = std::unique_ptr<PgConnection>(new PgConnection(conn));
  // Notices (a CREATE ... IF NOT EXISTS that exists) are not errors.
  PQsetNoticeProcessor(
      conn, [](void*, const char*) {}, nullptr);
  return connection;
}

PgConnection::~PgConnection() { PQfinish(conn_); }

bool PgConnection::Broken() const { return PQstatus(conn_) != CONNECTION_OK; }

int PgConnection::BackendPid() const { return PQbackendPID(conn_); }

absl::StatusOr<std::vector<std::string>> PgConnection::WaitForNotifications(
    absl::Duration timeout) {
  const auto lost = [&] {
    return WithSqlState(
        absl::UnavailableError(absl::StrCat(
            "postgresql: the connection was lost (waiting for "
            "notifications): ",
            absl::StripTrailingAsciiWhitespace(PQerrorMessage(conn_)))),
        kConnectionFailure);
  };
  std::vector<std::string> payloads;
  // Takes what has arrived: PQnotifies only returns what PQconsumeInput read.
  const auto take = [&]() -> bool {
    if (PQconsumeInput(conn_) == 0) return false;
    while (PGnotify* n = PQnotifies(conn_)) {
      payloads.emplace_back(n->extra != nullptr ? n->extra : "");
      PQfreemem(n);
    }
    return true;
  };
  if (!take()) return lost();
  if (!payloads.empty()) return payloads;
  const absl::Time deadline = absl::Now() + timeout;
  for (;;) {
    const absl::Duration left = deadline - absl::Now();
    if (left <= absl::ZeroDuration()) return payloads;
    pollfd fd{PQsocket(conn_), POLLIN, 0};
    if (fd.fd < 0) return lost();
    const int ready = poll(&fd, 1,
                           static_cast<int>(absl::ToInt64Milliseconds(
                               left + absl::Milliseconds(1))));
    if (ready < 0 && errno != EINTR) return lost();
    if (ready <= 0) continue;
    if (!take() || Broken()) return lost();
    if (!payloads.empty()) return payloads;
  }
}

absl::Status PgConnection::ErrorOf(pg_result* result,
                                   absl::string_view what) const {
  const char* field = result != nullptr
                          ? PQresultErrorField(result, PG_DIAG_SQLSTATE)
                          : nullptr;
  const std::string state = field != nullptr ? field : "";
  const std::string message(absl::StripTrailingAsciiWhitespace(
      result != nullptr ? PQresultErrorMessage(result)
                        : PQerrorMessage(conn_)));
  if (result != nullptr) PQclear(result);
  if (Broken() || state.empty()) {
    return WithSqlState(
        absl::UnavailableError(absl::StrCat(
            "postgresql: the connection was lost (", what, "): ", message)),
        kConnectionFailure);
  }
  // Class 53, insufficient resources (53100 disk full, 53200 out of memory):
  // RESOURCE_EXHAUSTED, which the engine waits out as it does SQLite's full
  // disk, and the API reports as such. Class 57P0x, the server shutting down
  // or starting up: UNAVAILABLE.
  if (absl::StartsWith(state, "53")) {
    return WithSqlState(
        absl::ResourceExhaustedError(absl::StrCat(
            "postgresql: the database server is out of space or memory (", what,
            "): ", message)),
        state);
  }
  if (absl::StartsWith(state, "57P0")) {
    return WithSqlState(
        absl::UnavailableError(
            absl::StrCat("postgresql: the database server is not available (",
                         what, "): ", message)),
        state);
  }
  return WithSqlState(
      absl::InternalError(absl::StrCat("postgresql: ", what, ": ", message)),
      state);
}

absl::Status PgConnection::Exec(absl::string_view sql) {
  pg_result* result = PQexec(conn_, std::string(sql).c_str());
  const ExecStatusType status =
      result != nullptr ? PQresultStatus(result) : PGRES_FATAL_ERROR;
  if (status == PGRES_COMMAND_OK || status == PGRES_TUPLES_OK) {
    PQclear(result);
    return absl::OkStatus();
  }
  return ErrorOf(result, sql.substr(0, 40));
}

absl::StatusOr<PgResult> PgConnection::Query(const std::string& sql,
                                             const PgParams& params) {
  auto it = prepared_.find(sql);
  if (it == prepared_.end()) {
    const std::string name = absl::StrCat("evo", prepared_.size());
    pg_result* prepared = PQprepare(conn_, name.c_str(), sql.c_str(),
                                    params.size(), params.types().data());
    if (prepared == nullptr || PQresultStatus(prepared) != PGRES_COMMAND_OK) {
      return ErrorOf(prepared, absl::StrCat("preparing ", sql));
    }
    PQclear(prepared);
    it = prepared_.emplace(sql, name).first;
  }
  std::vector<const char*> values(static_cast<size_t>(params.size()));
  std::vector<int> lengths(values.size());
  std::vector<int> formats(values.size(), 1);
  for (size_t i = 0; i < values.size(); ++i) {
    values[i] = params.nulls()[i] ? nullptr : params.values()[i].data();
    lengths[i] = static_cast<int>(params.values()[i].size());
  }
  pg_result* result =
      PQexecPrepared(conn_, it->second.c_str(), params.size(), values.data(),
                     lengths.data(), formats.data(), /*resultFormat=*/1);
  const ExecStatusType status =
      result != nullptr ? PQresultStatus(result) : PGRES_FATAL_ERROR;
  if (status == PGRES_COMMAND_OK || status == PGRES_TUPLES_OK) {
    return PgResult(result);
  }
  return ErrorOf(result, sql.substr(0, 60));
}

absl::StatusOr<int64_t> PgConnection::QueryInt(const std::string& sql,
                                               const PgParams& params) {
  absl::StatusOr<PgResult> result = Query(sql, params);
  if (!result.ok()) return result.status();
  if (result->rows() < 1) {
    return absl::InternalError(
        absl::StrCat("postgresql: no row from ", sql.substr(0, 60)));
  }
  return result->Int(0, 0);
}

bool IsConnectionLost(const absl::Status& status) {
  return absl::StartsWith(SqlStateOf(status), "08");
}

bool IsRetryable(const absl::Status& status) {
  const std::string state = SqlStateOf(status);
  return state == "40001" || state == "40P01" || state == "23505" ||
         absl::StartsWith(state, "08") || absl::StartsWith(state, "57P0");
}

}  // namespace evo::storage::internal
