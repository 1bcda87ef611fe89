// SPDX-License-Identifier: Apache-2.0
#include "cdli/protocol/receive.hpp"

namespace cdli::protocol {

void RxStats::record(CodecStatus s) {
  switch (s) {
    case CodecStatus::kOk:
      break;
    case CodecStatus::kUnknownId:
    case CodecStatus::kNodeOutOfRange:
      ++unknown_id;
      break;
    case CodecStatus::kWrongFormat:
      ++wrong_format;
      break;
    case CodecStatus::kWrongLength:
      ++wrong_dlc;
      break;
    case CodecStatus::kOutOfRange:
    case CodecStatus::kBadValueCount:
      ++out_of_range;
      break;
    case CodecStatus::kBadCrc:
      ++bad_crc;
      break;
  }
}

void RxStats::record(SeqVerdict v) {
  switch (v) {
    case SeqVerdict::kAcceptFirst:
    case SeqVerdict::kAccept:
    case SeqVerdict::kResync:
      ++accepted;
      break;
    case SeqVerdict::kDuplicate:
      ++duplicate;
      break;
    case SeqVerdict::kStale:
      ++stale;
      break;
  }
}

}  // namespace cdli::protocol
