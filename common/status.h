#ifndef IBR_COMMON_STATUS_H_
#define IBR_COMMON_STATUS_H_

#include <string_view>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "absl/strings/string_view.h"

// Our Abseil (20220623) has no status macros; these are the two we use.

// Returns from the enclosing function if `expr` (an absl::Status) is not OK.
#define IBR_RETURN_IF_ERROR(expr)              \
  do {                                         \
    ::absl::Status ibr_status_ = (expr);       \
    if (!ibr_status_.ok()) return ibr_status_; \
  } while (false)

#define IBR_STATUS_CONCAT_INNER_(a, b) a##b
#define IBR_STATUS_CONCAT_(a, b) IBR_STATUS_CONCAT_INNER_(a, b)

// `IBR_ASSIGN_OR_RETURN(auto x, StatusOrExpr())`: declares/assigns the value, or
// returns the error from the enclosing function.
#define IBR_ASSIGN_OR_RETURN(lhs, expr) \
  IBR_ASSIGN_OR_RETURN_IMPL_(IBR_STATUS_CONCAT_(ibr_statusor_, __LINE__), lhs, expr)

#define IBR_ASSIGN_OR_RETURN_IMPL_(statusor, lhs, expr)    \
  auto statusor = (expr);                                  \
  if (!statusor.ok()) return std::move(statusor).status(); \
  lhs = std::move(statusor).value()

namespace ibr {

// Returns `status` with `context` and ": " put in front of its message, keeping
// its code. Used to say which file or field an error from below was about.
absl::Status Annotate(const absl::Status& status, absl::string_view context);

}  // namespace ibr

#endif  // IBR_COMMON_STATUS_H_
