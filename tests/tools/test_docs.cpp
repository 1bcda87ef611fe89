// SPDX-License-Identifier: Apache-2.0
// docs/protocol.md and docs/cdli.dbc must be what the table generates, and the DBC must decode
// the codec's frames to the same physical values (an independent, DBC-driven decoder).
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <fstream>
#include <map>
#include <regex>
#include <sstream>

#include "cdli/protocol/protocol.hpp"
#include "protocol_doc.hpp"

using namespace cdli::protocol;

namespace {

std::string read_file(const std::string& path) {
  std::ifstream in(path);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

struct DbcSignal {
  std::string name;
  unsigned start = 0;
  unsigned size = 0;
  bool is_signed = false;
  double scale = 1;
  double offset = 0;
  double min = 0;
  double max = 0;
  bool is_float = false;
};

struct DbcMessage {
  std::string name;
  unsigned dlc = 0;
  std::vector<DbcSignal> signals;
};

std::map<unsigned, DbcMessage> parse_dbc(const std::string& text) {
  std::map<unsigned, DbcMessage> out;
  const std::regex bo(R"(^BO_ (\d+) (\w+): (\d+) (\w+)$)");
  const std::regex sg(
      R"(^ SG_ (\w+) : (\d+)\|(\d+)@1([+-]) \(([^,]+),([^)]+)\) \[([^|]+)\|([^\]]+)\] \"[^\"]*\" \w+$)");
  const std::regex vt(R"(^SIG_VALTYPE_ (\d+) (\w+) : 1;$)");
  std::istringstream in(text);
  std::string line;
  unsigned current = 0;
  while (std::getline(in, line)) {
    std::smatch m;
    if (std::regex_match(line, m, bo)) {
      current = static_cast<unsigned>(std::stoul(m[1]));
      out[current] = DbcMessage{m[2], static_cast<unsigned>(std::stoul(m[3])), {}};
    } else if (std::regex_match(line, m, sg)) {
      DbcSignal s;
      s.name = m[1];
      s.start = static_cast<unsigned>(std::stoul(m[2]));
      s.size = static_cast<unsigned>(std::stoul(m[3]));
      s.is_signed = (m[4] == "-");
      s.scale = std::stod(m[5]);
      s.offset = std::stod(m[6]);
      s.min = std::stod(m[7]);
      s.max = std::stod(m[8]);
      out[current].signals.push_back(s);
    } else if (std::regex_match(line, m, vt)) {
      for (auto& s : out[static_cast<unsigned>(std::stoul(m[1]))].signals) {
        if (s.name == m[2]) s.is_float = true;
      }
    }
  }
  return out;
}

double dbc_decode(const DbcSignal& s, const cdli::can::Frame& f) {
  std::uint64_t raw = 0;
  for (unsigned b = 0; b < s.size; ++b) {
    const unsigned bit = s.start + b;
    raw |= static_cast<std::uint64_t>((f.data[bit / 8] >> (bit % 8)) & 1U) << b;
  }
  if (s.is_float) {
    const auto u = static_cast<std::uint32_t>(raw);
    float x;
    std::memcpy(&x, &u, 4);
    return x;
  }
  double v = static_cast<double>(raw);
  if (s.is_signed && (raw >> (s.size - 1)) != 0U) v -= std::ldexp(1.0, static_cast<int>(s.size));
  return v * s.scale + s.offset;
}

}  // namespace

TEST(GeneratedDocs, ProtocolMdIsUpToDateWithTheTable) {
  const std::string committed = read_file(std::string(CDLI_SOURCE_DIR) + "/docs/protocol.md");
  ASSERT_FALSE(committed.empty()) << "docs/protocol.md is missing";
  EXPECT_EQ(committed, cdli::tools::protocol_markdown()) << "run `make docs` and commit the result";
}

TEST(GeneratedDocs, DbcIsUpToDateWithTheTable) {
  const std::string committed = read_file(std::string(CDLI_SOURCE_DIR) + "/docs/cdli.dbc");
  ASSERT_FALSE(committed.empty()) << "docs/cdli.dbc is missing";
  EXPECT_EQ(committed, cdli::tools::protocol_dbc()) << "run `make docs` and commit the result";
}

TEST(GeneratedDocs, ProtocolMdNamesEveryMessageIdAndField) {
  const std::string md = read_file(std::string(CDLI_SOURCE_DIR) + "/docs/protocol.md");
  for (const auto& m : kMessages) {
    char id[16];
    std::snprintf(id, sizeof(id), "0x%03X", static_cast<unsigned>(m.id_base));
    EXPECT_NE(md.find(id), std::string::npos) << m.name;
    EXPECT_NE(md.find(std::string("### ") + m.name), std::string::npos) << m.name;
    for (std::size_t k = 0; k < m.n_fields; ++k) {
      EXPECT_NE(md.find(std::string("`") + m.fields[k].name + "`"), std::string::npos)
          << m.name << "." << m.fields[k].name;
    }
  }
  EXPECT_NE(md.find("CRC-16/CCITT-FALSE"), std::string::npos);
}

TEST(GeneratedDocs, DbcDecodesCodecFramesToTheSamePhysicalValues) {
  const auto dbc = parse_dbc(read_file(std::string(CDLI_SOURCE_DIR) + "/docs/cdli.dbc"));
  std::size_t expected_messages = 0;
  for (const auto& m : kMessages) expected_messages += m.id_count;
  ASSERT_EQ(dbc.size(), expected_messages);
  for (const auto& m : kMessages) {
    for (std::uint8_t node = 0; node < m.id_count; node = static_cast<std::uint8_t>(node + 5U)) {
      std::vector<double> v;
      for (std::size_t k = 0; k < m.n_fields; ++k) {
        for (std::size_t e = 0; e < m.fields[k].count; ++e) {
          const FieldSpec& f = m.fields[k];
          double x = f.min + (f.max - f.min) * (0.3 + 0.05 * static_cast<double>(e));
          if (f.wire != WireType::f32) x = std::round((x - f.offset) / f.scale) * f.scale + f.offset;
          if (f.wire == WireType::f32) x = 1234.5;
          v.push_back(x);
        }
      }
      cdli::can::Frame fr;
      ASSERT_TRUE(encode_values(m, node, v.data(), v.size(), 0x77, fr).ok()) << m.name;
      const auto it = dbc.find(fr.id);
      ASSERT_NE(it, dbc.end()) << m.name;
      EXPECT_EQ(it->second.dlc, m.dlc);
      ASSERT_EQ(it->second.signals.size(), value_count(m)) << m.name;
      for (std::size_t i = 0; i < v.size(); ++i) {
        const DbcSignal& s = it->second.signals[i];
        if (s.name == "crc") continue;
        EXPECT_NEAR(dbc_decode(s, fr), v[i], 1e-6 * std::max(1.0, std::abs(v[i]))) << m.name << "." << s.name;
        EXPECT_LE(s.min, v[i]);
        EXPECT_GE(s.max, v[i]);
      }
    }
  }
}
