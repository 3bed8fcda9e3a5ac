// Checks for broken invariants (bugs, API misuse). They throw ocelli::CheckError with
// file:line so a test or the command line reports exactly where. Ordinary outcomes
// (bad input, missing markers) are returned as Status, see status.h.
#pragma once

#include <sstream>
#include <stdexcept>
#include <string>

namespace ocelli {

class CheckError : public std::logic_error {
 public:
  using std::logic_error::logic_error;
};

[[noreturn]] inline void CheckFailed(const char* file, int line, const char* expr,
                                     const std::string& message) {
  std::ostringstream os;
  os << file << ":" << line << ": check failed: " << expr;
  if (!message.empty()) os << " (" << message << ")";
  throw CheckError(os.str());
}

}  // namespace ocelli

#define OCELLI_CHECK(cond)                                             \
  do {                                                                 \
    if (!(cond)) ::ocelli::CheckFailed(__FILE__, __LINE__, #cond, ""); \
  } while (0)

#define OCELLI_CHECK_MSG(cond, msg)                                             \
  do {                                                                          \
    if (!(cond)) {                                                              \
      std::ostringstream ocelli_check_os_;                                      \
      ocelli_check_os_ << msg;                                                  \
      ::ocelli::CheckFailed(__FILE__, __LINE__, #cond, ocelli_check_os_.str()); \
    }                                                                           \
  } while (0)

#define OCELLI_CHECK_EQ(a, b) OCELLI_CHECK_MSG((a) == (b), (a) << " vs " << (b))
#define OCELLI_CHECK_LT(a, b) OCELLI_CHECK_MSG((a) < (b), (a) << " vs " << (b))
#define OCELLI_CHECK_LE(a, b) OCELLI_CHECK_MSG((a) <= (b), (a) << " vs " << (b))
#define OCELLI_CHECK_GT(a, b) OCELLI_CHECK_MSG((a) > (b), (a) << " vs " << (b))
#define OCELLI_CHECK_GE(a, b) OCELLI_CHECK_MSG((a) >= (b), (a) << " vs " << (b))
