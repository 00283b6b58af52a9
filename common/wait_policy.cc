#include "common/wait_policy.h"

#include <cstdlib>
#include <cstring>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_replace.h"

namespace ibr {

std::string DescribeWaitPolicy(const char* wait_policy, const char* spin_count, bool set_by_ibr) {
  // The values as the user wrote them, any comma made harmless for a CSV cell.
  auto value = [](const char* text) { return absl::StrReplaceAll(text, {{",", ";"}}); };
  if (set_by_ibr && wait_policy != nullptr && spin_count == nullptr &&
      std::strcmp(wait_policy, kFairWaitPolicy) == 0) {
    return absl::StrCat(kWaitPolicyVariable, "=", kFairWaitPolicy, " (ibr's default)");
  }
  std::string text;
  if (wait_policy != nullptr) absl::StrAppend(&text, kWaitPolicyVariable, "=", value(wait_policy));
  if (spin_count != nullptr) {
    absl::StrAppend(&text, text.empty() ? "" : " ", "GOMP_SPINCOUNT=", value(spin_count));
  }
  return text.empty() ? "libgomp's default (no variable set)" : text;
}

std::string WaitPolicyInUse() {
  return DescribeWaitPolicy(std::getenv(kWaitPolicyVariable), std::getenv("GOMP_SPINCOUNT"),
                            std::getenv(kWaitPolicySetByIbr) != nullptr);
}

}  // namespace ibr
