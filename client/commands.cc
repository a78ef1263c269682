#include "client/commands.h"

namespace mocast::client {

int& CommandResult() {
  static int result = 0;
  return result;
}

}  // namespace mocast::client
