// `evod evaluator`: a stateless member of an evaluator fleet. Serves
// evo.v1.Evo's BatchEvaluate only (server/service/evaluator_service.h), with
// health checking and reflection, for coordinators started with
// `evod --evaluators TARGET`. No database.
//
//   evod evaluator [--listen HOST:PORT] [--workers N]
//                  (--token-file FILE | --insecure-no-auth) [flags]
//
// Prints "evod listening on HOST:PORT" when ready (after "evod metrics on
// URL" with --metrics). SIGINT / SIGTERM: report NOT_SERVING to health
// checks, so coordinators send nothing new, let batches in flight finish, and
// exit 0.
#ifndef EVO_SERVER_EVOD_EVALUATOR_H_
#define EVO_SERVER_EVOD_EVALUATOR_H_

namespace evo {

// argv[0] is "evaluator". Precondition: BlockShutdownSignals() was called.
// Returns the exit code: 0 after a signal, 1 when serving fails, 2 for a bad
// command line.
int RunEvaluatorCommand(int argc, char** argv);

}  // namespace evo

#endif  // EVO_SERVER_EVOD_EVALUATOR_H_
