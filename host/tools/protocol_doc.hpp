// SPDX-License-Identifier: Apache-2.0
#pragma once
// docs/protocol.md and docs/cdli.dbc, generated from the message table.

#include <string>

namespace cdli::tools {

[[nodiscard]] std::string protocol_markdown();
[[nodiscard]] std::string protocol_dbc();

}  // namespace cdli::tools
