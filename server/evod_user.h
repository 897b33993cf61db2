// `evod user add|revoke|list`: account administration against the database file,
// whether or not an evod is serving it (storage::AdminAddUser).
#ifndef EVO_SERVER_EVOD_USER_H_
#define EVO_SERVER_EVOD_USER_H_

namespace evo {

// Runs `evod user ...`; `argv[0]` is "user". Returns the exit code: 0 done,
// 1 the operation failed, 2 a bad command line.
int RunUserCommand(int argc, char** argv);

}  // namespace evo

#endif  // EVO_SERVER_EVOD_USER_H_
