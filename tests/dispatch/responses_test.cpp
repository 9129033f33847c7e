// Response parsing, on lines taken from the real grbl 1.1h and grblHAL sessions in
// /work/shared/reference/grbl/ (NOTES section 6), and on garbage.
#include "dispatch/dispatch.hpp"

#include <gtest/gtest.h>

#include <random>

namespace shufa::dispatch {
namespace {

TEST(DispatchResponses, ClassifiesEveryKindOfLine) {
  EXPECT_EQ(classifyResponse("ok").kind, ResponseKind::Ok);
  EXPECT_EQ(classifyResponse("ok\r").kind, ResponseKind::Ok);
  const Response error = classifyResponse("error:22");
  EXPECT_EQ(error.kind, ResponseKind::Error);
  EXPECT_EQ(error.code, 22);
  const Response alarm = classifyResponse("ALARM:2");
  EXPECT_EQ(alarm.kind, ResponseKind::Alarm);
  EXPECT_EQ(alarm.code, 2);
  EXPECT_EQ(classifyResponse("<Idle|MPos:0.000,0.000,0.000|FS:0,0|Pn:PXYZRHS|Ov:100,100,100>").kind,
            ResponseKind::Status);
  EXPECT_EQ(classifyResponse("[VER:1.1h.20190830:]").kind, ResponseKind::Message);
  EXPECT_EQ(classifyResponse("[MSG:'$H'|'$X' to unlock]").kind, ResponseKind::Message);
  EXPECT_EQ(classifyResponse("Grbl 1.1h ['$' for help]").kind, ResponseKind::Banner);
  EXPECT_EQ(classifyResponse("GrblHAL 1.1f ['$' or '$HELP' for help]").kind, ResponseKind::Banner);
  EXPECT_EQ(classifyResponse("").kind, ResponseKind::Other);  // grbl's reset sends one
  EXPECT_EQ(classifyResponse("$130=200.000").kind, ResponseKind::Other);
  EXPECT_EQ(classifyResponse("okay").kind, ResponseKind::Other);
}

TEST(DispatchResponses, AnErrorThatIsNotANumberIsStillAnError) {
  // grbl 0.9 spelled errors out; a sender must stop on them all the same.
  const Response old = classifyResponse("error: Bad number format");
  EXPECT_EQ(old.kind, ResponseKind::Error);
  EXPECT_EQ(old.code, 0);
  EXPECT_EQ(classifyResponse("error:99999999999999999999").kind, ResponseKind::Error);
}

TEST(DispatchResponses, CodesHaveMeanings) {
  EXPECT_EQ(errorMeaning(22), "undefined feed rate");
  EXPECT_EQ(errorMeaning(20), "unsupported or invalid G-code command");
  EXPECT_EQ(errorMeaning(36), "unused value words in block");
  EXPECT_NE(errorMeaning(0).find("unknown"), std::string_view::npos);
  EXPECT_NE(errorMeaning(79).find("unknown"), std::string_view::npos);
  EXPECT_NE(errorMeaning(-5).find("unknown"), std::string_view::npos);
  EXPECT_NE(alarmMeaning(2).find("soft limit"), std::string_view::npos);
  EXPECT_NE(alarmMeaning(11).find("unknown"), std::string_view::npos);
  for (int code = 1; code <= 38; ++code) EXPECT_FALSE(errorMeaning(code).empty()) << code;
  for (int code = 1; code <= 10; ++code) EXPECT_FALSE(alarmMeaning(code).empty()) << code;
  EXPECT_EQ(describeResponse(classifyResponse("error:22")), "error:22 (undefined feed rate)");
}

TEST(DispatchStatus, ParsesGrblReports) {
  const auto run =
      parseStatusReport("<Run|MPos:0.000,0.000,0.000|FS:69,0|Pn:PXYZRHS|WCO:0.000,0.000,0.000>");
  ASSERT_TRUE(run);
  EXPECT_EQ(run->state, MachineState::Run);
  EXPECT_EQ(run->substate, -1);
  EXPECT_EQ(run->machine_pos, (std::vector<double>{0, 0, 0}));
  EXPECT_EQ(run->work_offset.size(), 3u);
  EXPECT_EQ(run->feed, 69);
  EXPECT_EQ(run->spindle, 0);
  EXPECT_FALSE(run->planner_blocks_free);

  const auto hold = parseStatusReport("<Hold:0|MPos:0.476,0.000,0.000|FS:0,0|Pn:PXYZRHS>");
  ASSERT_TRUE(hold);
  EXPECT_EQ(hold->state, MachineState::Hold);
  EXPECT_EQ(hold->substate, 0);
  EXPECT_DOUBLE_EQ(hold->machine_pos[0], 0.476);

  const auto jog = parseStatusReport("<Jog|MPos:0.000,0.000,0.000|FS:54,0|Pn:PXYZRHS>");
  ASSERT_TRUE(jog);
  EXPECT_EQ(jog->state, MachineState::Jog);
}

TEST(DispatchStatus, ParsesGrblHalFourAxisReports) {
  const auto run = parseStatusReport(
      "<Run|MPos:0.000,0.000,0.000,0.004|Bf:99,1023|FS:79,0|Ov:100,100,100|A:|H:0|TLR:0>");
  ASSERT_TRUE(run);
  EXPECT_EQ(run->state, MachineState::Run);
  ASSERT_EQ(run->machine_pos.size(), 4u);
  EXPECT_DOUBLE_EQ(run->machine_pos[3], 0.004);
  EXPECT_EQ(run->planner_blocks_free, 99);
  EXPECT_EQ(run->rx_bytes_free, 1023);

  const auto idle = parseStatusReport(
      "<Idle|MPos:3.000,4.000,-1.000,30.000|Bf:100,1023|FS:0,0|WCO:0.000,0.000,0.000,0.000>");
  ASSERT_TRUE(idle);
  EXPECT_EQ(idle->state, MachineState::Idle);
  EXPECT_EQ(idle->machine_pos, (std::vector<double>{3, 4, -1, 30}));
}

TEST(DispatchStatus, WorkPositionPlusOffsetIsTheMachinePosition) {
  const auto report = parseStatusReport("<Idle|WPos:1.000,2.000,3.000,4.000|F:0|Ln:17>");
  ASSERT_TRUE(report);
  EXPECT_TRUE(report->machine_pos.empty());
  EXPECT_EQ(report->line_number, 17);
  EXPECT_EQ(report->feed, 0);
  EXPECT_EQ(machinePosition(*report), (std::vector<double>{1, 2, 3, 4}));
  EXPECT_EQ(machinePosition(*report, {10, 10, 10, 10}), (std::vector<double>{11, 12, 13, 14}));
}

TEST(DispatchStatus, KnowsEveryState) {
  for (const std::string name :
       {"Idle", "Run", "Hold", "Jog", "Alarm", "Door", "Check", "Home", "Sleep"}) {
    const auto report = parseStatusReport("<" + name + "|MPos:0,0,0>");
    ASSERT_TRUE(report) << name;
    EXPECT_EQ(toString(report->state), name);
  }
  const auto door = parseStatusReport("<Door:2|MPos:0,0,0>");
  ASSERT_TRUE(door);
  EXPECT_EQ(door->substate, 2);
}

TEST(DispatchStatus, RefusesWhatIsNotAReport) {
  EXPECT_FALSE(parseStatusReport(""));
  EXPECT_FALSE(parseStatusReport("<>"));
  EXPECT_FALSE(parseStatusReport("<Dancing|MPos:0,0,0>"));
  EXPECT_FALSE(parseStatusReport("Idle|MPos:0,0,0"));
  EXPECT_FALSE(parseStatusReport("<Idle|MPos:0,0,0"));
  // A malformed field is left unset, the rest still read.
  const auto bad = parseStatusReport("<Idle|MPos:1,x,3|Bf:15|FS:7,0>");
  ASSERT_TRUE(bad);
  EXPECT_TRUE(bad->machine_pos.empty());
  EXPECT_FALSE(bad->planner_blocks_free);
  EXPECT_EQ(bad->feed, 7);
  // More values than any controller has axes.
  EXPECT_TRUE(parseStatusReport("<Idle|MPos:1,2,3,4,5,6,7,8,9,10,11>")->machine_pos.empty());
}

TEST(DispatchBuildInfo, ReadsGrbl) {
  const BuildInfo info = parseBuildInfo({"[VER:1.1h.20190830:]", "[OPT:V,15,128]"});
  EXPECT_EQ(info.version, "1.1h.20190830");
  EXPECT_EQ(info.option_codes, "V");
  EXPECT_EQ(info.planner_blocks, 15);
  EXPECT_EQ(info.rx_buffer_bytes, 128);
  EXPECT_FALSE(info.axis_count);
  EXPECT_TRUE(info.axis_letters.empty());
}

TEST(DispatchBuildInfo, ReadsGrblHal) {
  const BuildInfo info =
      parseBuildInfo({"[VER:1.1f.20260817:]", "[OPT:VNML+,100,1024,4,0]", "[AXS:4:XYZA]",
                      "[NEWOPT:ENUMS,RT+,TC,SED]", "[FIRMWARE:grblHAL]", "[SIGNALS:D]",
                      "[NVS STORAGE:*EEPROM]", "[DRIVER:Simulator]", "[DRIVER VERSION:260324]"});
  EXPECT_EQ(info.version, "1.1f.20260817");
  EXPECT_EQ(info.option_codes, "VNML+");
  EXPECT_EQ(info.planner_blocks, 100);
  EXPECT_EQ(info.rx_buffer_bytes, 1024);
  EXPECT_EQ(info.axis_count, 4);
  EXPECT_EQ(info.axis_letters, "XYZA");
  EXPECT_EQ(info.firmware, "grblHAL");
}

TEST(DispatchBuildInfo, IgnoresWhatItCannotRead) {
  const BuildInfo info = parseBuildInfo({"[OPT:V,lots,]", "[AXS:four]", "[OPT", "ok", ""});
  EXPECT_EQ(info.option_codes, "V");
  EXPECT_FALSE(info.planner_blocks);
  EXPECT_FALSE(info.rx_buffer_bytes);
  EXPECT_FALSE(info.axis_count);
  EXPECT_TRUE(parseBuildInfo({}).version.empty());
}

TEST(DispatchLineSplitter, SplitsAcrossReadsAndDropsCarriageReturns) {
  LineSplitter splitter;
  EXPECT_TRUE(splitter.feed("o").empty());
  EXPECT_EQ(splitter.feed("k\r\nerror:2"), (std::vector<std::string>{"ok"}));
  EXPECT_EQ(splitter.feed("2\r\n\r\nGrbl 1.1h ['$' for help]\r\n"),
            (std::vector<std::string>{"error:22", "", "Grbl 1.1h ['$' for help]"}));
}

TEST(DispatchLineSplitter, EscapesBytesThatAreNotPrintableAscii) {
  LineSplitter splitter;
  // A wrong baud rate: bytes that are not text, and would not be valid UTF-8 in JSON.
  const auto lines = splitter.feed(std::string("\xff\xfe ok\x01\tend\n"));
  ASSERT_EQ(lines.size(), 1u);
  EXPECT_EQ(lines[0], "\\xff\\xfe ok\\x01\\x09end");
}

TEST(DispatchLineSplitter, CutsOverlongLines) {
  LineSplitter splitter(8);
  const auto lines = splitter.feed(std::string(100'000, 'x') + "\nok\n");
  ASSERT_EQ(lines.size(), 2u);
  EXPECT_EQ(lines[0], std::string(8, 'x'));
  EXPECT_EQ(lines[1], "ok");
}

TEST(DispatchResponses, GarbageNeverThrows) {
  std::mt19937 random(7);
  const std::string alphabet = "<>[]|:,.-+0123456789okerrorALARMIdleRunHoldMPosWPosBfFSOPTAXS\r\n";
  LineSplitter splitter(64);
  for (int trial = 0; trial < 5000; ++trial) {
    std::string line;
    const int length = static_cast<int>(random() % 48);
    for (int i = 0; i < length; ++i) {
      const bool any_byte = random() % 8 == 0;
      line.push_back(any_byte ? static_cast<char>(random() % 256)
                              : alphabet[random() % alphabet.size()]);
    }
    EXPECT_NO_THROW({
      classifyResponse(line);
      if (const auto report = parseStatusReport("<" + line + ">")) machinePosition(*report, {1});
      parseBuildInfo({"[OPT:" + line + "]", "[AXS:" + line + "]", "[VER:" + line + "]"});
      splitter.feed(line);
    });
  }
}

// ---- work coordinates, $# and $$ ---------------------------------------------------------------

TEST(DispatchWorkPosition, IsWPosElseMPosLessTheOffset) {
  // A report after `G10 L20 P1 X0 Y-60 Z90 A-30` at MPos 0 (the power-up case).
  const auto with_offset = parseStatusReport(
      "<Idle|MPos:0.000,0.000,0.000,0.000|FS:0,0|WCO:0.000,60.000,-90.000,30.000>");
  ASSERT_TRUE(with_offset);
  EXPECT_EQ(workPosition(*with_offset), (std::vector<double>{0, -60, 90, -30}));
  // WCO comes every 10-30 reports: without it the offset known from before applies.
  const auto without = parseStatusReport("<Idle|MPos:5.000,0.000,0.000,0.000|FS:0,0>");
  ASSERT_TRUE(without);
  EXPECT_EQ(workPosition(*without, {0, 60, -90, 30}), (std::vector<double>{5, -60, 90, -30}));
  EXPECT_TRUE(workPosition(*without).empty());  // never assumed zero
  const auto wpos = parseStatusReport("<Idle|WPos:1.000,2.000,3.000,4.000|FS:0,0>");
  ASSERT_TRUE(wpos);
  EXPECT_EQ(workPosition(*wpos), (std::vector<double>{1, 2, 3, 4}));
  EXPECT_TRUE(workPosition(*without, {1, 2}).empty());  // an offset of another axis count
}

TEST(DispatchParameters, ReadsGrblsHashAnswer) {
  // grbl 1.1's `$#` answer, with a G54 and a G92 offset set.
  const std::vector<std::string> lines = {"[G54:0.000,60.000,-90.000,30.000]",
                                          "[G55:0.000,0.000,0.000,0.000]",
                                          "[G28:0.000,0.000,0.000,0.000]",
                                          "[G92:1.000,0.000,0.000,0.000]",
                                          "[TLO:0.000]",
                                          "[PRB:0.000,0.000,0.000,0.000:0]",
                                          "ok"};
  const auto parameters = parseParameters(lines);
  EXPECT_EQ(parameters.at("G54"), (std::vector<double>{0, 60, -90, 30}));
  EXPECT_EQ(parameters.at("TLO"), (std::vector<double>{0}));
  EXPECT_EQ(parameters.count("PRB"), 0u);
  EXPECT_EQ(workOffsetOf(parameters), (std::vector<double>{1, 60, -90, 30}));
  EXPECT_TRUE(workOffsetOf(parseParameters({"[G54:0.000,60.000,-90.000,30.000]"})).empty());
  EXPECT_TRUE(parseParameters({"[G54:1,x,3]", "G54:1,2,3", "[G54:]"}).empty());
}

TEST(DispatchSettings, ReadsTheTranscriptsDollarDollar) {
  // Lines of the grblHAL `$$` answer in shared/reference/grbl/grblhal-session.txt, and
  // grbl 0.9's form with a comment.
  const auto settings =
      parseSettings({"$10=511", "$110=500.000", "$123=10.000", "$130=200.000",
                     "$111=3600.000 (y max rate, mm/min)", "$x=1", "$5=", "ok", "[MSG:...]", "$$"});
  EXPECT_EQ(settings.at(10), 511);
  EXPECT_EQ(settings.at(110), 500);
  EXPECT_EQ(settings.at(111), 3600);
  EXPECT_EQ(settings.at(123), 10);
  EXPECT_EQ(settings.size(), 5u);
}

TEST(DispatchLineTimes, SumTheInverseTimeMoves) {
  const auto times = plannedLineTimes({"G21 G90 G94", "G1 X1 Y2 Z3 A4 F900", "G93",
                                       "; character 1 stroke 1, job stroke 1", "G1 X2 F60",
                                       "G1 X3 F120 ; half a second", "G94", "M2"});
  EXPECT_EQ(times, (std::vector<double>{0, 0, 0, 0, 1, 1.5, 1.5, 1.5}));
}

}  // namespace
}  // namespace shufa::dispatch
