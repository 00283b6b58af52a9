#ifndef IBR_COMMON_WAIT_POLICY_H_
#define IBR_COMMON_WAIT_POLICY_H_

// The OpenMP wait policy of a process: how libgomp's threads wait for work
// at the end of a parallel loop, as OMP_WAIT_POLICY and GOMP_SPINCOUNT set it.

#include <string>

namespace ibr {

// The variable and the value `ibr` may set.
inline constexpr char kWaitPolicyVariable[] = "OMP_WAIT_POLICY";
inline constexpr char kFairWaitPolicy[] = "passive";
// Set to "1" beside it where `ibr` set it, so that the process (and the
// children it starts, which inherit both) knows the policy is ibr's.
inline constexpr char kWaitPolicySetByIbr[] = "IBR_WAIT_POLICY_SET";

// How a process with these variables (null: unset) waits, in words for a
// report: "OMP_WAIT_POLICY=passive (ibr's default)" where `set_by_ibr` and
// the value is ibr's, else the variables set ("OMP_WAIT_POLICY=active",
// "GOMP_SPINCOUNT=10000", both space-separated), or "libgomp's default (no
// variable set)". Never contains a comma.
std::string DescribeWaitPolicy(const char* wait_policy, const char* spin_count, bool set_by_ibr);

// DescribeWaitPolicy of this process's environment.
std::string WaitPolicyInUse();

}  // namespace ibr

#endif  // IBR_COMMON_WAIT_POLICY_H_
