#pragma once
// The built CLI as a user runs it, for the tests that run it through a shell. The test's target
// defines URBANDICT_CLI, the CLI's path.
#include <string>

#include "support/test_support.hpp"

#ifndef URBANDICT_CLI
#error "support/cli.hpp needs URBANDICT_CLI, the path of the built CLI"
#endif

namespace urbandict::test {

// The command line "<quoted CLI path> args", for run_command; args are passed to the shell as
// they are, so quote what needs it (shell_quote).
inline std::string cli(const std::string& args) { return shell_quote(URBANDICT_CLI) + " " + args; }

}  // namespace urbandict::test
