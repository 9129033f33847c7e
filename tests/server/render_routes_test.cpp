// The preview routes over real HTTP: frames of a job at a time from a camera, the paper view
// of its ink, the MJPEG stream of the whole writing and the live view during dispatch.
#include <opencv2/imgcodecs.hpp>

#include "server/running_server.hpp"

namespace shufa::server {
namespace {

using nlohmann::json;
using test_support::kYongPng;
using test_support::RunningServer;
using test_support::ServerTest;

cv::Mat decode(const std::string& bytes, int flags = cv::IMREAD_COLOR) {
  return cv::imdecode(std::vector<unsigned char>(bytes.begin(), bytes.end()), flags);
}

std::string plannedJob(RunningServer& server) {
  const std::string character = server.upload(kYongPng)["id"];
  return server.post("/api/jobs", {{"character", character}}, 201)["id"];
}

/// The JPEG parts of a multipart/x-mixed-replace body.
std::vector<cv::Mat> parts(const std::string& body) {
  std::vector<cv::Mat> frames;
  size_t at = 0;
  while ((at = body.find("--shufa-frame\r\n", at)) != std::string::npos) {
    const size_t length_at = body.find("Content-Length: ", at);
    const size_t start = body.find("\r\n\r\n", at) + 4;
    const size_t length = std::stoul(body.substr(length_at + 16, start - length_at - 20));
    frames.push_back(decode(body.substr(start, length)));
    at = start + length;
  }
  return frames;
}

TEST_F(ServerTest, FramesShowTheJobAtATimeFromACamera) {
  RunningServer server(data_dir_);
  const json about = server.get("/api/render");
  ASSERT_EQ(about["available"], true) << about;
  EXPECT_TRUE(about["renderer"].is_string());
  const std::string job = plannedJob(server);
  const auto frame = [&](const std::string& query) {
    auto result = server.client().Get(("/api/jobs/" + job + "/frame?" + query).c_str());
    EXPECT_TRUE(result);
    if (!result) return cv::Mat();
    EXPECT_EQ(result->status, 200) << result->body.substr(0, 200);
    return decode(result->body);
  };
  const cv::Mat start = frame("t=0");
  ASSERT_FALSE(start.empty());
  EXPECT_EQ(start.size(), cv::Size(640, 480));
  const cv::Mat small = frame("t=0&w=320&h=240&format=jpeg");
  EXPECT_EQ(small.size(), cv::Size(320, 240));
  // Later the arm has moved; from elsewhere the picture changes; the same query repeats.
  EXPECT_GT(cv::norm(start, frame("t=3"), cv::NORM_L1), 0);
  EXPECT_GT(cv::norm(start, frame("t=0&az=120"), cv::NORM_L1), 0);
  EXPECT_EQ(cv::norm(start, frame("t=0"), cv::NORM_L1), 0);
  for (const std::string bad : {"t=-1", "t=x", "el=90", "w=10", "format=gif", "dist=0"}) {
    auto result = server.client().Get(("/api/jobs/" + job + "/frame?" + bad).c_str());
    ASSERT_TRUE(result);
    EXPECT_EQ(result->status, 400) << bad;
    EXPECT_TRUE(json::parse(result->body).contains("error"));
  }
  server.get("/api/jobs/0123456789abcdef/frame", 404);
}

TEST_F(ServerTest, InkLiesInTheInputFrameAndGrowsWithTime) {
  RunningServer server(data_dir_);
  const std::string job = plannedJob(server);
  auto result = server.client().Get(("/api/jobs/" + job + "/ink.png").c_str());
  ASSERT_TRUE(result);
  ASSERT_EQ(result->status, 200);
  const cv::Mat ink = decode(result->body, cv::IMREAD_GRAYSCALE);
  const cv::Mat input = decode(kYongPng, cv::IMREAD_GRAYSCALE);
  ASSERT_EQ(ink.size(), input.size());
  const cv::Mat written = ink < 128, original = input < 128;
  const double both = cv::countNonZero(written & original);
  const double either = cv::countNonZero(written | original);
  EXPECT_GT(both / either, 0.3) << "the ink does not lie over the input";
  result = server.client().Get(("/api/jobs/" + job + "/ink.png?t=0").c_str());
  ASSERT_TRUE(result);
  EXPECT_EQ(cv::countNonZero(decode(result->body, cv::IMREAD_GRAYSCALE) < 128), 0);
  result = server.client().Get(("/api/jobs/" + job + "/ink.png?t=3").c_str());
  ASSERT_TRUE(result);
  const int partial = cv::countNonZero(decode(result->body, cv::IMREAD_GRAYSCALE) < 128);
  EXPECT_GT(partial, 0);
  EXPECT_LT(partial, cv::countNonZero(written));
}

TEST_F(ServerTest, StreamPlaysTheWholeWritingAsJpegParts) {
  RunningServer server(data_dir_);
  const std::string job = plannedJob(server);
  const double duration = server.get("/api/jobs/" + job)["duration_s"];
  // 10x real time at 10 frames a second: a frame per simulated second, the last at the end.
  auto result =
      server.client().Get(("/api/jobs/" + job + "/stream?speed=10&fps=10&w=320&h=240").c_str());
  ASSERT_TRUE(result);
  ASSERT_EQ(result->status, 200);
  EXPECT_EQ(result->get_header_value("Content-Type"),
            "multipart/x-mixed-replace; boundary=shufa-frame");
  const auto frames = parts(result->body);
  EXPECT_EQ(frames.size(), static_cast<size_t>(std::ceil(duration)) + 1);
  for (const auto& frame : frames) EXPECT_EQ(frame.size(), cv::Size(320, 240));
  // From the middle on, fewer frames.
  result = server.client().Get(("/api/jobs/" + job + "/stream?speed=10&fps=10&w=320&h=240&from=" +
                                std::to_string(duration / 2))
                                   .c_str());
  ASSERT_TRUE(result);
  EXPECT_LT(parts(result->body).size(), frames.size());
}

TEST_F(ServerTest, LiveViewFollowsTheDispatchedJobUntilItEnds) {
  RunningServer server(data_dir_, 1);  // real time
  const std::string job = plannedJob(server);
  server.post("/api/jobs/" + job + "/dispatch", json::object(), 202);
  std::string body;
  size_t frames = 0;
  auto result = server.client().Get(("/api/jobs/" + job + "/live?fps=10&w=160&h=120").c_str(),
                                    [&](const char* data, size_t length) {
                                      body.append(data, length);
                                      frames = parts(body).size();
                                      return frames < 5;  // a few frames, then hang up
                                    });
  EXPECT_GE(frames, 5u);
  const auto seen = parts(body);
  EXPECT_EQ(seen.back().size(), cv::Size(160, 120));
  server.post("/api/stop", json::object(), 200);
  EXPECT_EQ(server.waitForJob(job, "cancelled")["state"], "cancelled");
  // Once the job has ended, the live view is its last frame and ends.
  result = server.client().Get(("/api/jobs/" + job + "/live?fps=10&w=160&h=120").c_str());
  ASSERT_TRUE(result);
  EXPECT_LE(parts(result->body).size(), 2u);
}

}  // namespace
}  // namespace shufa::server
