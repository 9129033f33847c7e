// Jobs: planning (with preflight), dispatch to the controller, pause, resume, cancel, and
// their Server-Sent Events.
#include <chrono>
#include <cstdio>
#include <numbers>
#include <thread>

#include "control/input.hpp"
#include "control/recovery.hpp"
#include "machine/machine.hpp"
#include "render/render.hpp"
#include "style/style.hpp"

#include "app_impl.hpp"
#include "requests.hpp"

namespace shufa::server {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

std::string formatSeconds(double seconds) {
  char text[32];
  std::snprintf(text, sizeof text, "%.1f s", seconds);
  return text;
}

json jobJson(const JobRow& row, const std::optional<JobStatus>& live) {
  json plan = row.plan_json.empty() ? json::object() : json::parse(row.plan_json);
  plan.erase("gcode");
  plan.erase("arm_file");
  plan.erase("first_q_deg");
  plan["id"] = row.id;
  plan["character"] = row.character_id;
  plan["style"] = row.style;
  plan["arm"] = row.arm;
  plan["state"] = nameOf(live ? live->state : row.state);
  plan["progress"] = live ? live->progress : row.progress;
  plan["error"] = live ? live->error : row.error;
  plan["last_acked_line"] = live ? live->last_acked_line : row.last_acked_line;
  plan["position_deg"] = live ? json(live->position_deg) : json::array();
  const json run = live ? runJson(*live) : json::parse(row.run_json.empty() ? "{}" : row.run_json);
  for (const char* key : {"elapsed_s", "remaining_s", "last_acked_stroke", "lines_total"})
    plan[key] = run.value(key, json(0));
  if (plan.contains("board")) plan["strokes"] = plan["board"]["strokes"].size();
  plan["created_at"] = row.created_at;
  plan["updated_at"] = row.updated_at;
  return plan;
}

/// Each character's cell on the board: [u, v, side] in millimetres.
json cellsJson(const control::Layout& layout, const std::vector<control::BoardStroke>& strokes) {
  int characters = 0;
  for (const auto& stroke : strokes) characters = std::max(characters, stroke.character + 1);
  json cells = json::array();
  for (int c = 0; c < characters; ++c) {
    const cv::Point2d corner = control::cellCorner(layout, c);
    cells.push_back({corner.x, corner.y, layout.cell_mm});
  }
  return cells;
}

/// The teacher's type of each labelled stroke, by stroke index.
std::map<int, std::string> teacherTypes(const std::vector<LabelRow>& labels) {
  std::map<int, std::string> types;
  for (const auto& label : labels) types[label.stroke] = label.type;
  return types;
}

json planJob(App::Impl& impl, const json& body) {
  const std::string character_id = stringField(body, "character", "");
  if (character_id.empty()) throw HttpError(400, "\"character\" (an id) is required");
  const auto row = impl.store.character(character_id);
  if (!row) throw HttpError(404, "no character " + character_id);
  const std::string style_name = stringField(body, "style", "kai-mean");
  const std::string arm_name = stringField(body, "arm", "paper-4dof");
  if (!style::isValidStyleName(style_name) || !style::isValidStyleName(arm_name)) {
    throw HttpError(400, "style and arm are plain names (letters, digits, - and _)");
  }
  const std::string style_file =
      style::findStyleFile(style_name, (impl.store.dataDir() / "styles").string());
  if (!fs::exists(style_file)) throw HttpError(404, "no style " + style_name);
  const fs::path arm_file = impl.armFile(arm_name);
  if (arm_file.empty()) throw HttpError(404, "no arm " + arm_name);
  const style::Style style = style::readStyle(style_file);
  const control::Arm arm = control::readArm(arm_file.string());
  const control::PlanParams params = planParamsFromBody(body);
  control::JobPlan plan;
  try {
    plan = control::planJob(control::charactersOf(json::parse(row->result_json),
                                                  teacherTypes(impl.store.labels(character_id))),
                            style, arm, params);
  } catch (const control::PlanError& error) {
    throw HttpError(422, error.what());
  }
  json strokes = json::array();
  for (const auto& stroke : plan.strokes) {
    json points = json::array();
    for (const auto& p : stroke.points_mm) points.push_back({p.x, p.y});
    strokes.push_back({{"character", stroke.character},
                       {"stroke", stroke.stroke},
                       {"type", stroke.type},
                       {"points_mm", points},
                       {"depth_mm", stroke.depth_mm},
                       {"width_mm", stroke.width_mm}});
  }
  json preflight = {{"ok", plan.preflight.ok}, {"message", plan.preflight.message}};
  if (!plan.preflight.ok) {
    preflight["board_mm"] = {plan.preflight.board_mm.x, plan.preflight.board_mm.y};
  }
  json stored = {{"preflight", preflight},
                 {"duration_s", plan.program.duration_s},
                 {"board",
                  {{"strokes", strokes},
                   {"cell_mm", params.layout.cell_mm},
                   {"cells", cellsJson(params.layout, plan.strokes)}}},
                 // The placement, for the preview's paper view (the inverse of the fit).
                 {"layout", layoutJson(params.layout)},
                 {"style_anchors", params.style_anchors}};
  if (plan.preflight.ok) {
    const auto lines = control::toGcode(arm, plan.program);
    stored["lines"] = lines.size();
    stored["gcode"] = lines;
    json first_q = json::array();
    for (double q : plan.program.waypoints.front().q_rad)
      first_q.push_back(q * 180 / std::numbers::pi);
    stored["first_q_deg"] = first_q;
  } else {
    stored["lines"] = 0;
  }
  JobRow job;
  job.character_id = character_id;
  job.style = style_name;
  job.arm = arm_name;
  // The arm file as planned with: dispatch refuses the job if it has changed since.
  stored["arm_file"] = readFileBytes(arm_file);
  job.plan_json = stored.dump();
  const std::string id = impl.store.addJob(job);
  const auto saved = impl.store.job(id);
  return jobJson(*saved, std::nullopt);
}

}  // namespace

// Checked whole against the arm, then on the controller from where the arm is (so that a
// refusal is an answer, 409 with what to do, not a failed job), then started; the runner
// checks again on its own connection before the first line.
void App::Impl::dispatchJob(const JobRow& row, const json& body) {
  const json plan = json::parse(row.plan_json);
  if (!plan["preflight"]["ok"].get<bool>())
    throw HttpError(409,
                    "the job failed preflight: " + plan["preflight"]["message"].get<std::string>());
  // A stopped or failed job may go again (whole, or from a stroke); a done one is history.
  if (row.state != JobState::kPlanned && row.state != JobState::kCancelled &&
      row.state != JobState::kFailed) {
    throw HttpError(
        409, "the job is " + std::string(nameOf(row.state)) + ", not planned, cancelled or failed");
  }
  const fs::path arm_file = armFile(row.arm);
  if (arm_file.empty())
    throw HttpError(409, "the job's arm " + row.arm + " is gone: plan the job again");
  if (!plan.contains("arm_file") || readFileBytes(arm_file) != plan["arm_file"])
    throw HttpError(
        409, "the arm file " + row.arm + " has changed since the job was planned: plan it again");
  const control::Arm arm = control::readArm(arm_file.string());
  const auto lines = plan["gcode"].get<std::vector<std::string>>();
  const control::JointProgram job = render::programFromGcode(lines, arm);
  for (const auto& waypoint : job.waypoints)
    if (!control::withinLimits(arm, waypoint.q_rad))
      throw HttpError(
          409, "the job has a joint value beyond arm " + row.arm + "'s limits: plan it again");
  const int from_stroke = body.contains("from_stroke")
                              ? static_cast<int>(numberField(body, "from_stroke", 1, 1, 1e6))
                              : 0;
  if (from_stroke > 0 && from_stroke > control::strokeCount(job))
    throw HttpError(400, "\"from_stroke\" is 1 to " + std::to_string(control::strokeCount(job)));
  const bool allow_slow = body.value("allow_slow", false);
  machine::JobStart start;
  std::string why;
  try {
    if (!runner->exclusive(
            arm, [&](machine::Machine& m) { start = machine::prepareJob(m, job, from_stroke - 1); },
            &why))
      throw HttpError(409, why);
  } catch (const dispatch::DispatchError&) {
    // A controller that does not answer fails the job itself, stored with the reason.
    start = machine::JobStart{};
  }
  if (!start.problem.empty())
    throw HttpError(409, "nothing sent: " + start.problem,
                    {{"remedy", std::string(machine::toString(start.remedy))}});
  if (start.slowed() && !allow_slow)
    throw HttpError(
        409,
        "the controller's own rates and accelerations would slow this job from " +
            formatSeconds(start.planned_s) + " to about " + formatSeconds(start.controller_s) +
            ": configure the controller from the arm file (POST /api/controller/configure), "
            "or dispatch with {\"allow_slow\": true}",
        {{"remedy", "configure"},
         {"planned_s", start.planned_s},
         {"controller_s", start.controller_s}});
  const auto builder = [job, lines, from_stroke](machine::Machine& m) {
    const machine::JobStart again = machine::prepareJob(m, job, from_stroke - 1);
    if (!again.problem.empty()) throw machine::MachineRefused(again.problem);
    return from_stroke > 0 ? again.lines : lines;
  };
  if (!runner->start(row.id, arm, builder, &why)) throw HttpError(409, why);
}

void App::Impl::addJobRoutes() {
  guard(Method::kPost, "/api/jobs",
        [this](const httplib::Request& request, httplib::Response& response) {
          sendJson(response, planJob(*this, parseBody(request)), 201);
        });
  guard(Method::kGet, "/api/jobs", [this](const httplib::Request&, httplib::Response& response) {
    json list = json::array();
    for (const auto& row : store.jobs(100)) list.push_back(jobJson(row, runner->status(row.id)));
    sendJson(response, {{"jobs", list}});
  });
  guard(Method::kGet, std::string("/api/jobs/") + kIdPattern,
        [this](const httplib::Request& request, httplib::Response& response) {
          const auto row = store.job(request.matches[1]);
          if (!row) throw HttpError(404, "no job " + std::string(request.matches[1]));
          sendJson(response, jobJson(*row, runner->status(row->id)));
        });
  // Server-Sent Events: the job as GET /api/jobs/{id} shows it, whenever it changes (at most
  // every 0.2 s, and every 5 s as a heartbeat), until it is done, failed or cancelled.
  guard(Method::kGet, std::string("/api/jobs/") + kIdPattern + "/events",
        [this](const httplib::Request& request, httplib::Response& response) {
          const std::string id = request.matches[1];
          if (!store.job(id)) throw HttpError(404, "no job " + id);
          eventStream(response, "job", [this, id] {
            const auto row = store.job(id);
            if (!row) throw std::runtime_error("the job is gone");
            return jobJson(*row, runner->status(id));
          });
        });
  guard(Method::kPost, std::string("/api/jobs/") + kIdPattern + "/(dispatch|pause|resume|cancel)",
        [this](const httplib::Request& request, httplib::Response& response) {
          const std::string id = request.matches[1], action = request.matches[2];
          const auto row = store.job(id);
          if (!row) throw HttpError(404, "no job " + id);
          if (action == "dispatch") {
            dispatchJob(*row, parseBody(request));
            // The runner stored "running" itself, before its thread could store the end.
            sendJson(response, jobJson(*store.job(id), runner->status(id)), 202);
            return;
          }
          const bool ok = action == "pause"    ? runner->pause(id)
                          : action == "resume" ? runner->resume(id)
                                               : runner->cancel(id);
          if (!ok) throw HttpError(409, "cannot " + action + " job " + id + " now");
          sendJson(response, jobJson(*store.job(id), runner->status(id)));
        });
}

}  // namespace shufa::server
