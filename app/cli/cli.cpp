#include "app/cli/cli.hpp"

#include <cmath>
#include <filesystem>
#include <iomanip>
#include <iostream>
#include <sstream>

#include "app/cli/cli_internal.hpp"
#include "app/cli/command_specs.hpp"
#include "core/common/atomic_file.hpp"
#include "core/common/error.hpp"
#include "core/world/scene_file.hpp"

namespace handey {
namespace cli {

const std::string& Args::require(const std::string& key) const {
  auto it = options_.find(key);
  if (it == options_.end()) throw InputError("", "--" + key, "required option is missing");
  return it->second;
}

const Body& requirePart(const Scene& scene, const std::string& scene_path,
                        const std::string& name) {
  const Body* body = scene.findBody(name);
  if (body == nullptr) throw InputError(scene_path, "--part", "no body named '" + name + "'");
  if (body->role != BodyRole::Part) {
    throw InputError(scene_path, "--part", "body '" + name + "' is not a part (role part)");
  }
  return *body;
}

std::string planTaskPath(const Plan& plan, const std::string& plan_path) {
  namespace fs = std::filesystem;
  if (plan.task.empty()) throw InputError(plan_path, "task", "the plan names no task file");
  if (fs::exists(plan.task)) return plan.task;
  const fs::path beside = fs::path(plan_path).parent_path() / plan.task;
  if (fs::path(plan.task).is_relative() && fs::exists(beside)) return beside.string();
  throw InputError(plan_path, "task",
                   "task file '" + plan.task + "' not found (as written, nor beside the plan)");
}

void requirePlanMatchesScene(const Plan& plan, const Scene& scene, const std::string& plan_path,
                             const std::string& scene_path) {
  const auto require = [&](const std::string& part, const std::string& field) {
    const Body* body = scene.findBody(part);
    if (body == nullptr || body->role != BodyRole::Part) {
      throw InputError(plan_path, field,
                       "'" + part + "' is not a part of " + scene_path +
                           ": the plan was made for another scene");
    }
  };
  for (size_t k = 0; k < plan.task_steps.size(); ++k) {
    require(plan.task_steps[k].part, "task_steps[" + std::to_string(k) + "].part");
  }
  for (size_t k = 0; k < plan.ops.size(); ++k) {
    if (!plan.ops[k].part.empty())
      require(plan.ops[k].part, "steps[" + std::to_string(k) + "].part");
  }
}

ScenePlan loadScenePlan(const Args& args) {
  const std::string& scene_path = args.require("scene");
  ScenePlan out{loadScene(scene_path), Plan{}, args.require("plan")};
  out.plan = loadPlan(out.plan_path);
  requirePlanMatchesScene(out.plan, out.scene, out.plan_path, scene_path);
  return out;
}

std::optional<HeldPart> heldPart(const Args& args, const Scene& scene, const ArmModel& arm,
                                 const Eigen::VectorXd& q) {
  if (auto name = args.get("held")) {
    const Body* body = scene.findBody(*name);
    if (!body)
      throw InputError(scene.source, "--held", "no body named '" + *name + "' in the scene");
    if (body->role != BodyRole::Part) {
      throw InputError(scene.source, "--held",
                       "'" + *name + "' is " + (body->role == BodyRole::Obstacle ? "an " : "") +
                           toString(body->role) + ", not a part");
    }
    // Held where it is now relative to the tool (as if just grasped), unless the scene holds it.
    const Pose in_tool =
        scene.held() == *name ? scene.heldInTool() : Pose(arm.toolPose(q).inverse() * body->pose);
    return HeldPart{*name, in_tool};
  }
  if (scene.held()) return HeldPart{*scene.held(), scene.heldInTool()};
  return std::nullopt;
}

bool anyInView(const std::vector<Eigen::Vector3d>& world_points, const CameraModel& camera) {
  const Pose world_to_camera = camera.pose.inverse();
  for (const Eigen::Vector3d& p : world_points) {
    const Eigen::Vector3d c = world_to_camera * p;
    if (c.z() <= 0) continue;
    const Eigen::Vector2d uv = camera.project(c);
    if (uv.x() >= 0 && uv.y() >= 0 && uv.x() <= camera.width - 1 && uv.y() <= camera.height - 1)
      return true;
  }
  return false;
}

std::optional<std::string> Args::get(const std::string& key) const {
  auto it = options_.find(key);
  if (it == options_.end()) return std::nullopt;
  return it->second;
}

Eigen::VectorXd Args::vector(const std::string& key, int size) const {
  const std::string& text = require(key);
  std::vector<double> values;
  std::stringstream ss(text);
  std::string item;
  while (std::getline(ss, item, ',')) {
    size_t used = 0;
    double v = 0.0;
    try {
      v = std::stod(item, &used);
    } catch (const std::exception&) {
      used = 0;
    }
    // Skip trailing blanks so "1, 2" is accepted but "1x" is not.
    while (used < item.size() && std::isspace(static_cast<unsigned char>(item[used]))) ++used;
    if (item.empty() || used != item.size()) {
      throw InputError("", "--" + key, "'" + item + "' is not a number (in '" + text + "')");
    }
    if (!std::isfinite(v)) {
      throw InputError("", "--" + key, "'" + item + "' is not a finite number");
    }
    values.push_back(v);
  }
  if (!text.empty() && text.back() == ',') {
    throw InputError("", "--" + key, "trailing comma in '" + text + "'");
  }
  if (size >= 0 && static_cast<int>(values.size()) != size) {
    throw InputError("", "--" + key,
                     "expected " + std::to_string(size) + " comma-separated numbers, got " +
                         std::to_string(values.size()) + " ('" + text + "')");
  }
  return Eigen::Map<Eigen::VectorXd>(values.data(), static_cast<Eigen::Index>(values.size()));
}

double Args::number(const std::string& key, double fallback) const {
  if (!has(key)) return fallback;
  return vector(key, 1)(0);
}

Pose Args::pose(const std::string& key) const {
  const Eigen::VectorXd v = vector(key, 6);
  return poseFromXyzRpy(v.head<3>(), v.tail<3>());
}

void Args::allow(const std::set<std::string>& option_keys,
                 const std::set<std::string>& flag_keys) const {
  for (const auto& [key, value] : options_) {
    if (!option_keys.count(key) && key != "out") {
      throw InputError("", "--" + key, "unknown option for '" + command_ + "'");
    }
  }
  for (const auto& key : flags_) {
    if (!flag_keys.count(key)) {
      throw InputError("", "--" + key, "unknown flag for '" + command_ + "'");
    }
  }
}

}  // namespace cli

int runCli(const std::vector<std::string>& argv, std::ostream& out, std::ostream& err) {
  using namespace cli;
  if (argv.empty() || argv[0] == "help" || argv[0] == "--help" || argv[0] == "-h") {
    printUsage(err);
    return argv.empty() ? 2 : 0;
  }
  const Command* command = nullptr;
  for (const auto& c : commands()) {
    if (c.name == argv[0]) command = &c;
  }
  if (!command) {
    err << "handey-cli: unknown command '" << argv[0] << "' (see handey-cli help)\n";
    return 2;
  }
  if (!command->run) {
    err << "handey-cli " << command->name << ": not in this program's commands\n";
    return 2;
  }
  try {
    std::map<std::string, std::string> options;
    std::set<std::string> flags;
    size_t first = 1;
    const bool asks_help = argv.size() >= 2 && (argv[1] == "--help" || argv[1] == "-h");
    if (!command->subcommands.empty() && !asks_help) {
      std::string known;
      for (const auto& sub : command->subcommands) known += (known.empty() ? "" : ", ") + sub;
      if (argv.size() < 2 || !command->subcommands.count(argv[1])) {
        throw InputError("", command->name,
                         "needs one of: " + known + " (e.g. handey-cli " + command->name + " " +
                             *command->subcommands.begin() + " ...)");
      }
      options["subcommand"] = argv[1];
      first = 2;
    }
    for (size_t i = first; i < argv.size(); ++i) {
      const std::string& word = argv[i];
      if (word == "--help" || word == "-h") {
        err << "usage: handey-cli " << command->name << " " << command->usage << "\n"
            << command->summary << "\n";
        return 0;
      }
      if (word.rfind("--", 0) != 0 || word.size() < 3) {
        throw InputError("", word, "unexpected argument (options are --key value)");
      }
      const std::string key = word.substr(2);
      if (command->flags.count(key)) {
        flags.insert(key);
        continue;
      }
      if (i + 1 >= argv.size()) throw InputError("", word, "needs a value");
      if (options.count(key)) throw InputError("", word, "given twice");
      options[key] = argv[++i];
    }
    Args args(command->name, std::move(options), std::move(flags));
    args.allow(command->options, command->flags);
    Outcome outcome = command->run(args, err);
    std::string text;
    if (outcome.json_lines) {
      for (const Json& line : outcome.json) text += line.dump() + "\n";
    } else {
      text = formatJson(outcome.json);
    }
    // A command that writes its own file under --out (render-depth) prints its JSON instead.
    if (auto file = args.get("out"); file && !command->options.count("out")) {
      writeFileAtomically(*file, text);
    } else {
      out << text << std::flush;
      // Output to a full disk or a closed pipe is lost: said, and not an exit 0.
      if (!out) {
        err << "handey-cli " << command->name
            << ": cannot write the result to standard output (a full disk or a closed pipe?)\n";
        return 2;
      }
    }
    return outcome.exit_code;
  } catch (const InputError& e) {
    err << "handey-cli " << command->name << ": " << e.what() << "\n";
    return 2;
  } catch (const nlohmann::json::exception& e) {
    err << "handey-cli " << command->name << ": " << e.what() << "\n";
    return 2;
  } catch (const std::invalid_argument& e) {
    // A non-finite number on its way out: a bug, but the user still gets a message, not a crash.
    err << "handey-cli " << command->name << ": internal error: " << e.what() << "\n";
    return 2;
  }
}

namespace cli {

const std::vector<Command>& commands() {
  // The specs with this program's run functions: a library of some commands leaves the others'
  // empty, and the launcher never sends it those.
  static const std::vector<Command> table = [] {
    std::vector<Command> all;
    for (const CommandSpec& spec : commandSpecs()) {
      Command c;
      c.name = spec.name;
      c.usage = spec.usage;
      c.summary = spec.summary;
      c.options = spec.options;
      c.flags = spec.flags;
      c.subcommands = spec.subcommands;
      const auto found = runners().find(spec.name);
      if (found != runners().end()) c.run = found->second;
      all.push_back(std::move(c));
    }
    return all;
  }();
  return table;
}

}  // namespace cli
int runCliMain(int argc, char** argv) {
  const std::vector<std::string> args(argv, argv + argc);
  try {
    return runCli(args, std::cout, std::cerr);
  } catch (const std::exception& e) {
    std::cerr << "handey-cli: internal error: " << e.what() << "\n";
    return 2;  // an escaped exception is still reported as bad input, never a crash
  }
}

}  // namespace handey
