// `spb canopen`: commissioning and diagnosis of CANopen nodes over SocketCAN, as lely's coctl
// and socanmatic's canmat serve their users: scan, NMT, typed SDO upload and download, a dump
// of a node's PRL+ objects by name, the CiA 402 state and error code decoded, EMCY live. Not a
// real-time tool: it blocks on the socket with poll(). The protocol is the library's
// (hal/canopen: SdoClient, NMT, EMCY, the PRL+ object table); this file is options and output.

#include <poll.h>

#include <array>
#include <atomic>
#include <chrono>
#include <csignal>
#include <cstdio>
#include <cstring>
#include <memory>
#include <string>
#include <string_view>
#include <vector>

#include "spb/canopen_values.hpp"
#include "spb/commands.hpp"
#include "spb/hal/canopen/cia402.hpp"
#include "spb/hal/canopen/emcy.hpp"
#include "spb/hal/canopen/nmt.hpp"
#include "spb/hal/canopen/prl_objects.hpp"
#include "spb/hal/canopen/protocol.hpp"
#include "spb/hal/canopen/sdo_client.hpp"
#include "spb/port/linux/socket_can_bus.hpp"
#include "spb/printable.hpp"
#include "spb/strict_number.hpp"

namespace spb::app {

namespace {

namespace co = hal::canopen;
using hal::CanFrame;
using hal::Nanoseconds;
using Clock = std::chrono::steady_clock;

constexpr const char* kUsage =
    "usage: spb canopen --if IFACE [--timeout-ms N] COMMAND ARGS...\n"
    "Commissioning and diagnosis of CANopen nodes (CiA 301/402; the Schunk PRL+ objects named).\n"
    "NODE is a node id 1..127; INDEX:SUB is hexadecimal (0x optional, SUB 0 when left out).\n"
    "  scan                              nodes answering an SDO upload of 0x1000 (each id 1..127),\n"
    "                                    with device type, name (0x1008) and any heartbeat seen\n"
    "  nmt start|stop|preop|reset|reset-comm NODE|all\n"
    "                                    NMT command, then the heartbeats that show its effect\n"
    "                                    (for --seconds, default 0.5)\n"
    "  read NODE INDEX:SUB [TYPE]        SDO upload shown as TYPE (default: the PRL+ table's, else hex)\n"
    "  write NODE INDEX:SUB TYPE VALUE   SDO download (segmented when longer than 4 bytes)\n"
    "  dump NODE                         every PRL+ object by name: value, or the node's SDO abort\n"
    "  state NODE                        CiA 402 state (0x6041), mode (0x6061), error code (0x603F)\n"
    "                                    and error register (0x1001), decoded\n"
    "  emcy [--seconds S] [--count N]    EMCY frames decoded live, until S seconds, N frames or ^C\n"
    "TYPE: u8 u16 u32 i8 i16 i32 (VALUE decimal or 0x hex), str (text), hex (bytes, e.g. 0102ff).\n"
    "--timeout-ms: how long a node may take to answer an SDO request (default 200, 1..60000).\n"
    "Exit status: 0 done, 1 no answer, SDO abort or bus failure (one line naming node and object),\n"
    "2 invalid usage.\n";

std::atomic<bool> g_stop{false};
void on_signal(int) { g_stop.store(true); }

// The options of every subcommand; which ones a subcommand accepts is checked after parsing.
struct Options {
  const char* iface = nullptr;
  double timeout_ms = 200.0;
  double seconds = -1.0;  // < 0: not given
  std::int64_t count = 0;  // 0: not given
  bool timeout_given = false;
  std::vector<std::string_view> args;  // subcommand and its positional arguments
};

int usage_error(const std::string& message) {
  std::fprintf(stderr, "spb canopen: %s (see spb canopen --help)\n", message.c_str());
  return 2;
}

int runtime_error(const std::string& message) {
  std::fprintf(stderr, "spb canopen: %s\n", message.c_str());
  return 1;
}

// The bus and a monotonic clock; blocks in poll() between frames.
class Session {
 public:
  explicit Session(const Options& o) : timeout_(std::chrono::duration_cast<Nanoseconds>(
                                           std::chrono::duration<double, std::milli>(o.timeout_ms))),
                                       timeout_ms_(o.timeout_ms) {}

  bool open(const char* iface) {
    port::linux_::SocketCanConfig config;
    config.interface = iface;
    const Status s = bus_.open(config);
    if (!s.ok()) {
      (void)runtime_error(std::string("cannot open ") + in_quotes(iface) + ": " + to_string(s.error()) + " (" +
                          bus_.error_message() + ")");
      return false;
    }
    return true;
  }
  port::linux_::SocketCanBus& bus() { return bus_; }
  [[nodiscard]] Nanoseconds now() const {
    return std::chrono::duration_cast<Nanoseconds>(Clock::now() - start_);
  }
  [[nodiscard]] Nanoseconds timeout() const { return timeout_; }
  [[nodiscard]] double timeout_ms() const { return timeout_ms_; }

  // Hands every pending frame to `on_frame`, or waits for one until `until` (at most 10 ms,
  // so timeouts are seen). False with `error` on a receive failure (bus-off, I/O).
  template <class OnFrame>
  bool pump(OnFrame&& on_frame, Nanoseconds until, std::string& error) {
    (void)bus_.flush();
    for (int n = 0; n < 256; ++n) {
      CanFrame f;
      hal::CanBus& port = bus_;
      const Result<bool> r = port.receive(f);
      if (!r.ok()) {
        error = std::string("receiving: ") + to_string(r.status().error());
        return false;
      }
      if (!r.value()) {
        if (n > 0) return true;
        const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(until - now()).count();
        if (left <= 0) return true;
        pollfd p{bus_.native_handle(), POLLIN, 0};
        (void)::poll(&p, 1, static_cast<int>(left < 10 ? left : 10));
        continue;
      }
      on_frame(f);
    }
    return true;
  }

 private:
  static inline port::linux_::SocketCanBus bus_{};
  Clock::time_point start_ = Clock::now();
  Nanoseconds timeout_;
  double timeout_ms_;
};

// The outcome of one blocking SDO transfer.
struct SdoOutcome {
  Status status;
  std::uint32_t abort = 0;
  std::vector<std::uint8_t> data;
};

std::string format_ms(double ms) {
  char b[32];
  std::snprintf(b, sizeof b, "%g ms", ms);
  return b;
}

std::string hex32(std::uint32_t v) {
  char b[16];
  std::snprintf(b, sizeof b, "0x%08X", static_cast<unsigned>(v));
  return b;
}

std::string hex_n(unsigned v, int digits) {
  char b[16];
  std::snprintf(b, sizeof b, "0x%0*X", digits, v);
  return b;
}

// Why a transfer failed, in words: "SDO abort 0x06020000 (object does not exist ...)".
std::string sdo_failure(const SdoOutcome& o, double timeout_ms) {
  switch (o.status.error()) {
    case Error::Timeout: return "no answer within " + format_ms(timeout_ms);
    case Error::Aborted: return "SDO abort " + hex32(o.abort) + " (" + co::describe_sdo_abort(o.abort) + ")";
    case Error::ProtocolError:
      return "malformed SDO response (sent abort " + hex32(o.abort) + ", " + co::describe_sdo_abort(o.abort) + ")";
    case Error::CapacityExceeded:
      return "value longer than " + std::to_string(co::SdoClient::kCapacity) + " bytes, more than spb's SDO client holds";
    default: return to_string(o.status.error());
  }
}

std::string where(std::uint8_t node, std::uint16_t index, std::uint8_t sub) {
  return "node " + std::to_string(node) + ", " + format_address(index, sub);
}

// Runs one SDO upload (upload = true) or download of `bytes` to completion; frames that are
// not this node's SDO responses go to `other`.
template <class Other>
SdoOutcome sdo_transfer(Session& s, std::uint8_t node, bool upload, std::uint16_t index, std::uint8_t sub,
                        const std::vector<std::uint8_t>& bytes, Other&& other) {
  SdoOutcome out;
  co::SdoClient client;
  out.status = client.bind(s.bus(), node, s.timeout());
  if (out.status.ok()) {
    out.status = upload ? client.upload(index, sub, s.now())
                        : client.download(index, sub, bytes.data(), bytes.size(), s.now());
  }
  std::string error;
  while (out.status.ok() && client.state() == co::SdoClient::State::Busy) {
    const bool ok = s.pump(
        [&](const CanFrame& f) {
          if (!client.handle(f, s.now())) other(f);
        },
        s.now() + std::chrono::milliseconds{10}, error);
    if (!ok) {
      client.cancel();
      out.status = Error::IoError;
      break;
    }
    client.update(s.now());
  }
  if (out.status.ok()) out.status = client.result();
  out.abort = client.abort_code();
  if (out.status.ok() && upload) out.data.assign(client.data(), client.data() + client.size());
  return out;
}

SdoOutcome sdo_upload(Session& s, std::uint8_t node, std::uint16_t index, std::uint8_t sub) {
  return sdo_transfer(s, node, true, index, sub, {}, [](const CanFrame&) {});
}

std::uint32_t le_value(const std::vector<std::uint8_t>& d) {
  std::uint32_t v = 0;
  for (std::size_t i = 0; i < d.size() && i < 4; ++i) v |= static_cast<std::uint32_t>(d[i]) << (8 * i);
  return v;
}

// ---- scan ----

int scan(Session& s) {
  struct Seen {
    bool heartbeat = false;
    co::NmtState state = co::NmtState::BootUp;
  };
  std::array<Seen, 128> seen{};
  auto watch = [&](const CanFrame& f) {
    if (const auto hb = co::parse_heartbeat(f)) seen[hb->node] = {true, hb->state};
  };
  // One client per id, requests sent in groups so the transmit queue never overflows; every
  // client times out on its own.
  auto clients = std::make_unique<std::array<co::SdoClient, 128>>();
  std::array<bool, 128> answered{};
  std::array<std::uint32_t, 128> device_type{};
  std::string error;
  std::uint8_t next = co::kMinNodeId;
  for (;;) {
    for (int burst = 0; burst < 8 && next <= co::kMaxNodeId && s.bus().pending() == 0; ++burst, ++next) {
      co::SdoClient& c = (*clients)[next];
      if (!c.bind(s.bus(), next, s.timeout()).ok() || !c.upload(co::object::kDeviceType, 0, s.now()).ok()) {
        return runtime_error("node " + std::to_string(next) + ": cannot send an SDO request on the bus");
      }
    }
    bool busy = next <= co::kMaxNodeId;
    for (std::uint8_t id = co::kMinNodeId; id < next; ++id) busy = busy || (*clients)[id].state() == co::SdoClient::State::Busy;
    if (!busy) break;
    const bool ok = s.pump(
        [&](const CanFrame& f) {
          if (f.id > co::kSdoTxBase && f.id <= co::kSdoTxBase + co::kMaxNodeId) {
            (void)(*clients)[f.id - co::kSdoTxBase].handle(f, s.now());
            return;
          }
          watch(f);
        },
        s.now() + std::chrono::milliseconds{2}, error);
    if (!ok) return runtime_error(error);
    for (std::uint8_t id = co::kMinNodeId; id < next; ++id) (*clients)[id].update(s.now());
  }
  int found = 0;
  for (std::uint8_t id = co::kMinNodeId; id <= co::kMaxNodeId; ++id) {
    const co::SdoClient& c = (*clients)[id];
    // An abort is an answer too: the node is there, without a readable 0x1000.
    answered[id] = c.state() == co::SdoClient::State::Done || c.result().error() == Error::Aborted;
    if (c.state() == co::SdoClient::State::Done) device_type[id] = c.value();
  }
  for (std::uint8_t id = co::kMinNodeId; id <= co::kMaxNodeId; ++id) {
    if (!answered[id] && !seen[id].heartbeat) continue;
    ++found;
    std::string line = "node " + std::to_string(id) + ":";
    const co::SdoClient& c = (*clients)[id];
    if (!answered[id]) {
      line += " no answer to SDO 0x1000:00 within " + format_ms(s.timeout_ms());
    } else if (c.state() == co::SdoClient::State::Done) {
      line += " device type " + hex32(device_type[id]) + " " + describe_device_type(device_type[id]);
      const SdoOutcome name = sdo_transfer(s, id, true, co::object::kDeviceName, 0, {}, watch);
      std::string text;
      std::string why;
      if (name.status.ok() && format_value(ValueType::Str, name.data.data(), name.data.size(), text, why)) {
        line += ", name " + text;
      } else {
        line += ", name: " + sdo_failure(name, s.timeout_ms());
      }
    } else {
      line += " 0x1000:00: SDO abort " + hex32(c.abort_code()) + " (" + co::describe_sdo_abort(c.abort_code()) + ")";
    }
    if (seen[id].heartbeat) line += std::string(", heartbeat ") + co::to_string(seen[id].state);
    std::printf("%s\n", line.c_str());
  }
  if (found == 0) {
    return runtime_error("no node answered (SDO 0x1000:00 to ids 1..127, " + format_ms(s.timeout_ms()) +
                         " each) and no heartbeat was seen");
  }
  std::printf("%d node%s found\n", found, found == 1 ? "" : "s");
  return 0;
}

// ---- nmt ----

int nmt(Session& s, std::string_view command, std::string_view target, double seconds) {
  struct Name {
    const char* name;
    co::NmtCommand command;
    co::NmtState expect;
  };
  static constexpr Name kNames[] = {
      {"start", co::NmtCommand::Start, co::NmtState::Operational},
      {"stop", co::NmtCommand::Stop, co::NmtState::Stopped},
      {"preop", co::NmtCommand::EnterPreOperational, co::NmtState::PreOperational},
      {"reset", co::NmtCommand::ResetNode, co::NmtState::BootUp},
      {"reset-comm", co::NmtCommand::ResetCommunication, co::NmtState::BootUp},
  };
  const Name* name = nullptr;
  for (const Name& n : kNames) {
    if (command == n.name) name = &n;
  }
  if (name == nullptr) {
    return usage_error("nmt " + in_quotes(command) + ": expected start, stop, preop, reset or reset-comm");
  }
  std::uint8_t node = 0;
  if (target != "all" && !parse_node(target, node)) {
    return usage_error("nmt " + std::string(name->name) + " " + in_quotes(target) + ": expected a node id 1..127 or all");
  }
  const Status sent = s.bus().send(co::nmt_frame(name->command, node));
  if (!sent.ok() && sent.error() != Error::WouldBlock) {
    return runtime_error(std::string("sending NMT ") + name->name + ": " + to_string(sent.error()));
  }
  const std::string who = node == 0 ? std::string("all nodes") : "node " + std::to_string(node);
  std::printf("NMT %s sent to %s\n", name->name, who.c_str());
  // What the heartbeats say afterwards: the first in the expected state (boot-up after a
  // reset), else the last one, per node.
  std::array<int, 128> state{};  // -1 none, else the NmtState byte
  state.fill(-1);
  std::array<bool, 128> confirmed{};
  const Nanoseconds end = s.now() + std::chrono::duration_cast<Nanoseconds>(std::chrono::duration<double>(seconds));
  std::string error;
  while (s.now() < end && !g_stop.load()) {
    const bool ok = s.pump(
        [&](const CanFrame& f) {
          const auto hb = co::parse_heartbeat(f);
          if (!hb || (node != 0 && hb->node != node) || confirmed[hb->node]) return;
          state[hb->node] = static_cast<int>(hb->state);
          confirmed[hb->node] = hb->state == name->expect;
        },
        end, error);
    if (!ok) return runtime_error(error);
    if (node != 0 && confirmed[node]) break;
  }
  int heard = 0;
  int wrong = 0;
  for (int id = co::kMinNodeId; id <= co::kMaxNodeId; ++id) {
    if (state[static_cast<std::size_t>(id)] < 0) continue;
    ++heard;
    const auto st = static_cast<co::NmtState>(state[static_cast<std::size_t>(id)]);
    std::printf("node %d: heartbeat %s\n", id, co::to_string(st));
    if (!confirmed[static_cast<std::size_t>(id)]) {
      ++wrong;
      std::fprintf(stderr, "spb canopen: node %d: heartbeat shows %s after NMT %s (expected %s)\n", id,
                   co::to_string(st), name->name, co::to_string(name->expect));
    }
  }
  if (heard == 0) {
    std::printf("%s: no heartbeat within %g s to confirm it (producer off: 0x1017 = 0?)\n", who.c_str(), seconds);
  }
  return wrong == 0 ? 0 : 1;
}

// ---- read / write ----

int read(Session& s, std::uint8_t node, std::uint16_t index, std::uint8_t sub, const ValueType* type) {
  const co::ObjectInfo* info = co::find_prl_object(index, sub);
  const ValueType t = type != nullptr ? *type : info != nullptr ? value_type_of(info->type) : ValueType::Hex;
  const SdoOutcome o = sdo_upload(s, node, index, sub);
  if (!o.status.ok()) return runtime_error(where(node, index, sub) + ": " + sdo_failure(o, s.timeout_ms()));
  std::string text;
  std::string why;
  if (!format_value(t, o.data.data(), o.data.size(), text, why)) {
    std::string raw;
    (void)format_value(ValueType::Hex, o.data.data(), o.data.size(), raw, why);
    return runtime_error(where(node, index, sub) + ": " + std::string(to_string(t)) + " needs " +
                         std::to_string(value_size(t)) + " bytes, the node sent " + std::to_string(o.data.size()) +
                         " (" + raw + ")");
  }
  std::printf("%s%s%s (%s): %s\n", where(node, index, sub).c_str(), info != nullptr ? " " : "",
              info != nullptr ? info->name : "", to_string(t), text.c_str());
  return 0;
}

int write(Session& s, std::uint8_t node, std::uint16_t index, std::uint8_t sub, ValueType t, std::string_view value) {
  std::vector<std::uint8_t> bytes;
  std::string why;
  if (!encode_value(t, value, co::SdoClient::kCapacity, bytes, why)) {
    return usage_error("write " + std::string(to_string(t)) + " " + in_quotes(value) + ": " + why);
  }
  const co::ObjectInfo* info = co::find_prl_object(index, sub);
  const SdoOutcome o = sdo_transfer(s, node, false, index, sub, bytes, [](const CanFrame&) {});
  if (!o.status.ok()) return runtime_error(where(node, index, sub) + ": " + sdo_failure(o, s.timeout_ms()));
  std::string text;
  (void)format_value(t, bytes.data(), bytes.size(), text, why);
  std::printf("%s%s%s (%s): written %s\n", where(node, index, sub).c_str(), info != nullptr ? " " : "",
              info != nullptr ? info->name : "", to_string(t), text.c_str());
  return 0;
}

// ---- dump ----

int dump(Session& s, std::uint8_t node) {
  const SdoOutcome first = sdo_upload(s, node, co::object::kDeviceType, 0);
  if (!first.status.ok() && first.status.error() != Error::Aborted) {  // no node there, or the bus failed
    return runtime_error(where(node, co::object::kDeviceType, 0) + ": " + sdo_failure(first, s.timeout_ms()));
  }
  const auto objects = co::prl_objects();
  std::printf("node %d: %zu objects of the PRL+ profile\n", node, objects.size());
  int failed = 0;
  for (const co::ObjectInfo& info : objects) {
    const ValueType t = value_type_of(info.type);
    const SdoOutcome o = info.index == co::object::kDeviceType && info.sub == 0 ? first
                                                                                : sdo_upload(s, node, info.index, info.sub);
    std::string text;
    std::string why;
    if (!o.status.ok()) {
      text = sdo_failure(o, s.timeout_ms());
      ++failed;
    } else if (!format_value(t, o.data.data(), o.data.size(), text, why)) {
      text = why;
      ++failed;
    }
    std::printf("%s  %-42s %-3s %s  %s\n", format_address(info.index, info.sub).c_str(), info.name, to_string(t),
                info.writable ? "rw" : "ro", text.c_str());
  }
  std::printf("node %d: %zu read, %d not\n", node, objects.size() - static_cast<std::size_t>(failed), failed);
  return 0;
}

// ---- state ----

int state(Session& s, std::uint8_t node) {
  namespace o = co::object;
  const SdoOutcome sw = sdo_upload(s, node, o::kStatusword, 0);
  if (!sw.status.ok()) return runtime_error(where(node, o::kStatusword, 0) + ": " + sdo_failure(sw, s.timeout_ms()));
  if (sw.data.size() != 2) {
    return runtime_error(where(node, o::kStatusword, 0) + ": " + std::to_string(sw.data.size()) +
                         " bytes, a statusword has 2");
  }
  const auto status = static_cast<std::uint16_t>(le_value(sw.data));
  std::printf("node %d: statusword %s: %s\n", node, hex_n(status, 4).c_str(), describe_statusword(status).c_str());
  auto line = [&](std::uint16_t index, const char* what, std::size_t size, auto&& describe) {
    const SdoOutcome r = sdo_upload(s, node, index, 0);
    std::string text;
    if (!r.status.ok()) {
      text = sdo_failure(r, s.timeout_ms());
    } else if (r.data.size() != size) {
      text = std::to_string(r.data.size()) + " bytes, expected " + std::to_string(size);
    } else {
      text = describe(le_value(r.data));
    }
    std::printf("node %d: %s (%s): %s\n", node, what, hex_n(index, 4).c_str(), text.c_str());
  };
  line(o::kModesOfOperationDisplay, "mode of operation", 1, [](std::uint32_t v) {
    const auto m = static_cast<std::int8_t>(v);
    return std::to_string(m) + ", " + co::describe_operation_mode(m);
  });
  line(o::kErrorCode, "error code", 2, [](std::uint32_t v) {
    return hex_n(v, 4) + ", " + co::describe_emcy(static_cast<std::uint16_t>(v));
  });
  line(o::kErrorRegister, "error register", 1, [](std::uint32_t v) {
    return hex_n(v, 2) + ", " + describe_error_register(static_cast<std::uint8_t>(v));
  });
  return 0;
}

// ---- emcy ----

int emcy(Session& s, const char* iface, double seconds, std::int64_t count) {
  if (seconds >= 0.0) {
    std::printf("listening for EMCY on %s for %g s\n", iface, seconds);
  } else {
    std::printf("listening for EMCY on %s until interrupted\n", iface);
  }
  std::fflush(stdout);
  const Nanoseconds end = seconds >= 0.0 ? s.now() + std::chrono::duration_cast<Nanoseconds>(std::chrono::duration<double>(seconds))
                                         : Nanoseconds::max();
  std::int64_t seen = 0;
  std::string error;
  while (!g_stop.load() && s.now() < end && (count == 0 || seen < count)) {
    const Nanoseconds until = std::min(end, s.now() + std::chrono::milliseconds{100});
    const bool ok = s.pump(
        [&](const CanFrame& f) {
          if (count != 0 && seen >= count) return;
          const auto m = co::parse_emcy(f);
          if (!m) return;
          ++seen;
          char vendor[32];
          std::snprintf(vendor, sizeof vendor, "%02x %02x %02x %02x %02x", m->vendor[0], m->vendor[1], m->vendor[2],
                        m->vendor[3], m->vendor[4]);
          std::printf("t=%.3f node %d: EMCY %s %s, error register %s (%s), vendor %s\n",
                      static_cast<double>(s.now().count()) * 1e-9, m->node, hex_n(m->error_code, 4).c_str(),
                      co::describe_emcy(m->error_code), hex_n(m->error_register, 2).c_str(),
                      describe_error_register(m->error_register).c_str(), vendor);
          std::fflush(stdout);
        },
        until, error);
    if (!ok) return runtime_error(error);
  }
  std::printf("%lld EMCY frame%s\n", static_cast<long long>(seen), seen == 1 ? "" : "s");
  return 0;
}

bool parse_option(const char* name, const char* value, Options& o, std::string& why) {
  auto bad = [&](const char* what) {
    why = std::string(in_quotes(name)) + " " + in_quotes(value) + ": " + what;
    return false;
  };
  if (std::strcmp(name, "--if") == 0 || std::strcmp(name, "--iface") == 0) {
    if (value[0] == '\0' || std::strlen(value) > 15) return bad("expected an interface name of 1 to 15 characters");
    o.iface = value;
    return true;
  }
  if (std::strcmp(name, "--timeout-ms") == 0) {
    if (!parse_decimal_in(value, 1.0, 60000.0, o.timeout_ms)) return bad("expected 1 to 60000 ms");
    o.timeout_given = true;
    return true;
  }
  if (std::strcmp(name, "--seconds") == 0) {
    if (!parse_decimal_in(value, 0.0, 1e6, o.seconds)) return bad("expected 0 to 1e6 seconds");
    return true;
  }
  if (std::strcmp(name, "--count") == 0) {
    if (!parse_integer(value, 1, 1'000'000'000, o.count)) return bad("expected a whole number from 1");
    return true;
  }
  why = "unknown option " + in_quotes(name);
  return false;
}

}  // namespace

int canopen_main(int argc, char** argv) {
  Options o;
  for (int i = 1; i < argc; ++i) {
    const char* a = argv[i];
    if (std::strcmp(a, "--help") == 0 || std::strcmp(a, "-h") == 0) {
      std::fputs(kUsage, stdout);
      return 0;
    }
    if (std::strcmp(a, "--") == 0) {  // the rest is positional (a string value may start with --)
      for (++i; i < argc; ++i) o.args.emplace_back(argv[i]);
      break;
    }
    if (a[0] == '-' && a[1] == '-') {
      if (i + 1 >= argc) return usage_error(in_quotes(a) + " needs a value");
      std::string why;
      if (!parse_option(a, argv[++i], o, why)) return usage_error(why);
      continue;
    }
    o.args.emplace_back(a);
  }
  if (o.iface == nullptr) return usage_error("--if IFACE is required");
  if (o.args.empty()) return usage_error("no command given (scan, nmt, read, write, dump, state, emcy)");
  const std::string_view command = o.args[0];
  const std::size_t positional = o.args.size() - 1;
  auto arity = [&](std::size_t min, std::size_t max, const char* form) {
    if (positional >= min && positional <= max) return true;
    (void)usage_error(std::string(command) + " takes " + form);
    return false;
  };
  if ((o.seconds >= 0.0 && command != "emcy" && command != "nmt") || (o.count != 0 && command != "emcy")) {
    return usage_error(std::string(o.count != 0 ? "--count" : "--seconds") + " does not apply to " +
                       in_quotes(command));
  }
  std::uint8_t node = 0;
  std::uint16_t index = 0;
  std::uint8_t sub = 0;
  ValueType type = ValueType::Hex;
  const bool with_node = command == "read" || command == "write" || command == "dump" || command == "state";
  if (command == "scan" || command == "emcy") {
    if (!arity(0, 0, "no arguments")) return 2;
  } else if (command == "nmt") {
    if (!arity(2, 2, "COMMAND NODE|all")) return 2;
  } else if (command == "read") {
    if (!arity(2, 3, "NODE INDEX:SUB [TYPE]")) return 2;
  } else if (command == "write") {
    if (!arity(4, 4, "NODE INDEX:SUB TYPE VALUE")) return 2;
  } else if (command == "dump" || command == "state") {
    if (!arity(1, 1, "NODE")) return 2;
  } else {
    return usage_error("unknown command " + in_quotes(command) + " (scan, nmt, read, write, dump, state, emcy)");
  }
  if (with_node && !parse_node(o.args[1], node)) {
    return usage_error(std::string(command) + " " + in_quotes(o.args[1]) + ": expected a node id 1..127");
  }
  if ((command == "read" || command == "write") && !parse_object_address(o.args[2], index, sub)) {
    return usage_error(std::string(command) + " " + in_quotes(o.args[2]) +
                       ": expected INDEX:SUB in hex (INDEX 1..FFFF, SUB 0..FF)");
  }
  const bool typed = (command == "read" && positional == 3) || command == "write";
  if (typed && !parse_value_type(o.args[3], type)) {
    return usage_error(std::string(command) + " " + in_quotes(o.args[3]) +
                       ": expected a type u8, u16, u32, i8, i16, i32, str or hex");
  }
  std::vector<std::uint8_t> checked;
  std::string why;
  if (command == "write" && !encode_value(type, o.args[4], co::SdoClient::kCapacity, checked, why)) {
    return usage_error("write " + std::string(to_string(type)) + " " + in_quotes(o.args[4]) + ": " + why);
  }

  Session session(o);
  if (!session.open(o.iface)) return 1;
  std::signal(SIGINT, on_signal);
  std::signal(SIGTERM, on_signal);
  int status = 2;
  if (command == "scan") status = scan(session);
  if (command == "nmt") status = nmt(session, o.args[1], o.args[2], o.seconds >= 0.0 ? o.seconds : 0.5);
  if (command == "read") status = read(session, node, index, sub, typed ? &type : nullptr);
  if (command == "write") status = write(session, node, index, sub, type, o.args[4]);
  if (command == "dump") status = dump(session, node);
  if (command == "state") status = state(session, node);
  if (command == "emcy") status = emcy(session, o.iface, o.seconds, o.count);
  std::fflush(stdout);
  session.bus().close();
  return status;
}

}  // namespace spb::app
