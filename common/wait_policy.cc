#include "common/wait_policy.h"

#include <unistd.h>

#include <cstdlib>
#include <cstring>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_replace.h"

namespace ibr {
namespace {

// Whether `entry` ("NAME=value") is the variable `name`, without libc.
bool IsVariable(const char* entry, const char* name) {
  while (*name != '\0' && *entry == *name) ++entry, ++name;
  return *name == '\0' && *entry == '=';
}

}  // namespace

void UseFairWaitPolicy(int /*argc*/, char** argv, char** envp) {
  // No allocation: libc is not initialised yet. An environment of more
  // variables than this keeps libgomp's default.
  constexpr int kMaxVariables = 4096;
  static char* env[kMaxVariables + 3];
  static char policy[] = "OMP_WAIT_POLICY=passive";  // kWaitPolicyVariable=kFairWaitPolicy
  static char marker[] = "IBR_WAIT_POLICY_SET=1";    // kWaitPolicySetByIbr=1
  int n = 0;
  for (char** entry = envp; *entry != nullptr; ++entry, ++n) {
    if (IsVariable(*entry, kWaitPolicyVariable) || IsVariable(*entry, "GOMP_SPINCOUNT") ||
        IsVariable(*entry, kWaitPolicySetByIbr) || n == kMaxVariables) {
      return;
    }
    env[n] = *entry;
  }
  env[n++] = policy;
  env[n++] = marker;
  env[n] = nullptr;
  execve("/proc/self/exe", argv, env);
}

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
