#ifndef IBR_COMMON_WAIT_POLICY_H_
#define IBR_COMMON_WAIT_POLICY_H_

// How the OpenMP threads of `ibr` wait for work at the end of a parallel loop.
// libgomp's default is to spin for a while before sleeping: on a machine with
// a core to spare that saves a wake-up, but where other processes want the
// cores (a viewer that also serves peers, a swarm on one machine) the spinning
// threads take the core from the thread that still has work, and a view takes
// several times its fair share. `ibr` runs its loops with threads that sleep
// at once (OMP_WAIT_POLICY=passive) unless the user names a policy.
//
// libgomp reads OMP_WAIT_POLICY and GOMP_SPINCOUNT once, in its constructor,
// before main; and libc's own initialisation resets the environment to the
// one the process was started with, so no constructor or .preinit_array
// function can set a variable for it. UseFairWaitPolicy therefore executes the
// binary again with the variable set, from the binary's .preinit_array: after
// the dynamic loader has mapped the libraries, before any of their
// constructors has run (no thread, no file, no state to carry over).

#include <string>

namespace ibr {

// The variable and value UseFairWaitPolicy sets.
inline constexpr char kWaitPolicyVariable[] = "OMP_WAIT_POLICY";
inline constexpr char kFairWaitPolicy[] = "passive";
// Set to "1" beside it, so that the process (and the children it starts,
// which inherit both) knows the policy is ibr's, and does not execute again.
inline constexpr char kWaitPolicySetByIbr[] = "IBR_WAIT_POLICY_SET";

// A .preinit_array function (it takes what the loader passes there): where
// `envp` sets none of OMP_WAIT_POLICY, GOMP_SPINCOUNT and IBR_WAIT_POLICY_SET,
// executes /proc/self/exe with the same `argv` (argv[0] included) and `envp`
// plus OMP_WAIT_POLICY=passive and IBR_WAIT_POLICY_SET=1, and does not
// return: the same process (pid, open files, signal dispositions) runs the
// command from the start, so its exit status is the command's. Returns
// otherwise, and where the exec fails (libgomp then keeps its default). Uses
// nothing that needs libc initialised.
void UseFairWaitPolicy(int argc, char** argv, char** envp);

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
