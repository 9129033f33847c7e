// Transports: URL forms and their errors, TCP against a local listener, serial against a
// pseudo-terminal (the master side stands in for the controller), and job files.
#include "dispatch/dispatch.hpp"

#include <gtest/gtest.h>
#include <netinet/in.h>
#include <pty.h>
#include <sys/socket.h>
#include <termios.h>
#include <unistd.h>

#include <atomic>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <thread>

namespace shufa::dispatch {
namespace {

// The message of the DispatchError that `action` throws; "" when it throws none.
template <typename Action>
std::string errorOf(Action action) {
  try {
    action();
  } catch (const DispatchError& error) {
    return error.what();
  }
  return {};
}

bool contains(const std::string& text, const std::string& part) {
  return text.find(part) != std::string::npos;
}

TEST(DispatchUrl, ParsesTcp) {
  const TransportUrl url = parseTransportUrl("tcp://127.0.0.1:23");
  EXPECT_EQ(url.scheme, TransportUrl::Scheme::Tcp);
  EXPECT_EQ(url.host, "127.0.0.1");
  EXPECT_EQ(url.port, 23);
  EXPECT_EQ(parseTransportUrl("tcp://arm.local:8080/").host, "arm.local");
  EXPECT_EQ(parseTransportUrl("tcp://[::1]:23").host, "::1");
}

TEST(DispatchUrl, ParsesSerialForms) {
  const TransportUrl url = parseTransportUrl("serial:///dev/ttyUSB0?baud=57600");
  EXPECT_EQ(url.scheme, TransportUrl::Scheme::Serial);
  EXPECT_EQ(url.device, "/dev/ttyUSB0");
  EXPECT_EQ(url.baud, 57600);
  EXPECT_EQ(parseTransportUrl("serial:///dev/ttyACM0").baud, 115200);
}

TEST(DispatchUrl, ExplainsBadUrls) {
  auto error = [](const std::string& url) { return errorOf([&] { parseTransportUrl(url); }); };
  EXPECT_TRUE(contains(error("http://arm:80"), "unknown scheme 'http'"));
  EXPECT_TRUE(contains(error("http://arm:80"), "tcp://HOST:PORT"));
  EXPECT_TRUE(contains(error("/dev/ttyUSB0"), "no scheme"));
  EXPECT_TRUE(contains(error("tcp://arm"), "no port"));
  EXPECT_TRUE(contains(error("tcp://arm:"), "port '' is not a number"));
  EXPECT_TRUE(contains(error("tcp://arm:70000"), "1 to 65535"));
  EXPECT_TRUE(contains(error("tcp://arm:2x"), "not a number"));
  EXPECT_TRUE(contains(error("tcp://:23"), "no host"));
  EXPECT_TRUE(contains(error("tcp://[::1:23"), "unclosed"));
  EXPECT_TRUE(contains(error("serial://dev/ttyUSB0"), "absolute path"));
  EXPECT_TRUE(contains(error("serial:///dev/ttyUSB0?baud=250000"), "not a standard rate"));
  EXPECT_TRUE(contains(error("serial:///dev/ttyUSB0?baud=fast"), "not a standard rate"));
  EXPECT_TRUE(contains(error("serial:///dev/ttyUSB0?parity=even"), "unknown option"));
  EXPECT_TRUE(contains(error("http://arm:80"), "'http://arm:80'"));  // names the URL
  EXPECT_TRUE(contains(errorOf([] { makeTransport("ftp://x:1"); }), "unknown scheme"));
}

TEST(DispatchTcp, ConnectsWritesReadsAndSeesTheClose) {
  const int listener = ::socket(AF_INET, SOCK_STREAM, 0);
  ASSERT_GE(listener, 0);
  sockaddr_in address{};
  address.sin_family = AF_INET;
  address.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  socklen_t size = sizeof address;
  ASSERT_EQ(::bind(listener, reinterpret_cast<sockaddr*>(&address), sizeof address), 0);
  ASSERT_EQ(::listen(listener, 1), 0);
  ASSERT_EQ(::getsockname(listener, reinterpret_cast<sockaddr*>(&address), &size), 0);
  const std::string url = "tcp://localhost:" + std::to_string(ntohs(address.sin_port));

  auto transport = openTransport(url, 2);
  EXPECT_TRUE(transport->isOpen());
  EXPECT_EQ(transport->describe(), url);
  const int peer = ::accept(listener, nullptr, nullptr);
  ASSERT_GE(peer, 0);
  transport->write("$I\n", 1);
  char buffer[16] = {};
  ASSERT_EQ(::read(peer, buffer, sizeof buffer), 3);
  EXPECT_EQ(std::string(buffer, 3), "$I\n");
  EXPECT_EQ(transport->read(0.05), "");  // nothing yet: a timeout, not an error
  ASSERT_EQ(::write(peer, "ok\r\n", 4), 4);
  EXPECT_EQ(transport->read(1), "ok\r\n");
  ::close(peer);
  EXPECT_TRUE(contains(errorOf([&] { transport->read(1); }), "closed by the controller"));
  ::close(listener);
}

TEST(DispatchTcp, RefusedConnectionNamesTheUrl) {
  // Port 1 on the loopback: nothing listens there in a test environment.
  const std::string error = errorOf([] { openTransport("tcp://127.0.0.1:1", 1); });
  EXPECT_TRUE(contains(error, "cannot connect to tcp://127.0.0.1:1")) << error;
}

TEST(DispatchSerial, OpensAPseudoTerminalRawAndTalksBothWays) {
  int master = -1, slave = -1;
  char name[256] = {};
  ASSERT_EQ(::openpty(&master, &slave, name, nullptr, nullptr), 0);
  auto transport = openTransport(std::string("serial://") + name + "?baud=115200");
  ASSERT_TRUE(transport->isOpen());

  termios settings{};
  ASSERT_EQ(::tcgetattr(slave, &settings), 0);
  EXPECT_EQ(settings.c_lflag & (ICANON | ECHO | ISIG), 0u);
  EXPECT_EQ(settings.c_cflag & CSIZE, static_cast<tcflag_t>(CS8));
  EXPECT_EQ(settings.c_cflag & (PARENB | CSTOPB), 0u);
  EXPECT_EQ(settings.c_oflag & OPOST, 0u);  // "\n" must leave as one byte
  EXPECT_EQ(::cfgetospeed(&settings), static_cast<speed_t>(B115200));

  // The controller's side: answers `ok` to each line it receives.
  std::atomic<int> lines_seen = 0;
  std::thread controller([&] {
    char byte;
    while (lines_seen < 2 && ::read(master, &byte, 1) == 1) {
      if (byte != '\n') continue;
      ++lines_seen;
      if (::write(master, "ok\r\n", 4) != 4) break;
    }
  });
  transport->write("G21 G90 G93\nG1 X1 F60\n", 1);
  std::string received;
  for (int tries = 0; tries < 50 && received.size() < 8; ++tries) received += transport->read(0.1);
  controller.join();
  EXPECT_EQ(received, "ok\r\nok\r\n");
  transport->close();
  EXPECT_FALSE(transport->isOpen());
  ::close(slave);
  ::close(master);
}

TEST(DispatchSerial, ExplainsADeviceThatIsNotThere) {
  const std::string error = errorOf([] { openTransport("serial:///dev/shufa-no-such-tty"); });
  EXPECT_TRUE(contains(error, "cannot open /dev/shufa-no-such-tty")) << error;
  // A file that is not a terminal.
  const std::string file = (std::filesystem::temp_directory_path() / "shufa-not-a-tty").string();
  std::ofstream(file) << "x";
  EXPECT_TRUE(contains(errorOf([&] { openTransport("serial://" + file); }), "not a terminal"));
  std::filesystem::remove(file);
}

TEST(DispatchJobFile, WritesLinesWholeAndReplacesAtomically) {
  const auto dir = std::filesystem::temp_directory_path() / "shufa-dispatch-job";
  std::filesystem::create_directories(dir);
  const std::string path = (dir / "job.gcode").string();
  std::ofstream(path) << "old";
  writeGcodeFile({"G21 G90 G93", "G1 X10.000 Y-5.000 Z0.000 A5.000 F120.0"}, path);
  std::stringstream text;
  text << std::ifstream(path).rdbuf();
  EXPECT_EQ(text.str(), "G21 G90 G93\nG1 X10.000 Y-5.000 Z0.000 A5.000 F120.0\n");
  EXPECT_EQ(std::distance(std::filesystem::directory_iterator(dir), {}), 1);  // no temporary
  EXPECT_TRUE(contains(errorOf([&] { writeGcodeFile({"G1", "G1\nX1"}, path); }), "newline"));
  text.str("");
  text << std::ifstream(path).rdbuf();
  EXPECT_EQ(text.str().substr(0, 12), "G21 G90 G93\n");  // the failed write changed nothing
  EXPECT_EQ(std::distance(std::filesystem::directory_iterator(dir), {}), 1);
  EXPECT_TRUE(contains(errorOf([&] { writeGcodeFile({"G1"}, (dir / "no/such/dir").string()); }),
                       "cannot write job file"));
  std::filesystem::remove_all(dir);
}

}  // namespace
}  // namespace shufa::dispatch
