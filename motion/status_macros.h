// RETURN_IF_ERROR / ASSIGN_OR_RETURN: the one pair of status-propagation
// macros used across mocast (the Debian 12 Abseil has no public equivalent).
#ifndef MOCAST_MOTION_STATUS_MACROS_H_
#define MOCAST_MOTION_STATUS_MACROS_H_

#include "absl/status/status.h"
#include "absl/status/statusor.h"

#define MOCAST_CONCAT_INNER_(a, b) a##b
#define MOCAST_CONCAT_(a, b) MOCAST_CONCAT_INNER_(a, b)

// Evaluates `expr` (an absl::Status); returns it from the enclosing function
// if it is not OK.
#define RETURN_IF_ERROR(expr)                                           \
  do {                                                                  \
    if (::absl::Status mocast_status_ = (expr); !mocast_status_.ok()) { \
      return mocast_status_;                                            \
    }                                                                   \
  } while (false)

// `ASSIGN_OR_RETURN(auto x, Foo());` evaluates Foo() (an absl::StatusOr<T>);
// on error returns its status, otherwise moves the value into `x`.
#define ASSIGN_OR_RETURN(lhs, expr)                                         \
  MOCAST_ASSIGN_OR_RETURN_IMPL_(MOCAST_CONCAT_(mocast_statusor_, __LINE__), \
                                lhs, expr)

#define MOCAST_ASSIGN_OR_RETURN_IMPL_(statusor, lhs, expr) \
  auto statusor = (expr);                                  \
  if (!statusor.ok()) return std::move(statusor).status(); \
  lhs = std::move(statusor).value()

#endif  // MOCAST_MOTION_STATUS_MACROS_H_
