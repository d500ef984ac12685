// The catalogue of bad inputs (tests/data/bad_inputs/catalogue.json): every malformed or hostile
// file runs through handey-cli, which must exit with 2 (not crash), print the exact message
// naming the file and the field, and write nothing: no --out file, no temporary, nothing in
// its working folder or beside the inputs.

#include <fcntl.h>
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include "tests/support/test_support.hpp"

namespace handey::test {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

const fs::path kFolder = fs::path(HANDEY_SOURCE_DIR) / "tests" / "data" / "bad_inputs";

struct Case {
  std::string name;
  std::string file;  ///< the file {case} names (in the folder, or generated; none for a device)
  std::vector<std::string> uses;  ///< other files of the folder it reads
  std::string generate_from;      ///< a seed file of the folder, grown to generate_size
  std::uintmax_t generate_size = 0;
  std::vector<std::string> args;
  int exit_code = 2;
  std::string names;    ///< the file the message must name (a file name, no folder)
  std::string field;    ///< the field the message must name
  std::string message;  ///< the exact message, after "handey-cli COMMAND: "
  bool prefix = false;  ///< message is the start of the line (the rest quotes invalid bytes)
};

// gtest names a failing case by this instead of dumping its bytes.
void PrintTo(const Case& c, std::ostream* os) { *os << c.name; }

std::string slurp(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  std::ostringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

// Why the catalogue could not be read ("" when it could); the cases are registered while the
// program starts, where an exception would abort it.
std::string& catalogueError() {
  static std::string error;
  return error;
}

std::vector<Case> parseCatalogue() {
  std::vector<Case> cases;
  const json doc = json::parse(slurp(kFolder / "catalogue.json"));
  for (const json& c : doc.at("cases")) {
    Case k;
    k.name = c.at("name").get<std::string>();
    if (c.contains("case")) k.file = c.at("case").get<std::string>();
    if (c.contains("uses")) k.uses = c.at("uses").get<std::vector<std::string>>();
    if (c.contains("generate")) {
      k.generate_from = c.at("generate").at("from").get<std::string>();
      k.generate_size = c.at("generate").at("size").get<std::uintmax_t>();
      k.file = c.at("generate").at("name").get<std::string>();
    }
    k.args = c.at("args").get<std::vector<std::string>>();
    k.exit_code = c.at("exit").get<int>();
    k.names = c.at("names").get<std::string>();
    k.field = c.at("field").get<std::string>();
    k.message = c.at("message").get<std::string>();
    k.prefix = c.value("prefix", false);
    cases.push_back(std::move(k));
  }
  return cases;
}

std::vector<Case> loadCatalogue() {
  try {
    return parseCatalogue();
  } catch (const std::exception& e) {
    catalogueError() = e.what();
    return {};
  }
}

const std::vector<Case>& catalogue() {
  static const std::vector<Case> cases = loadCatalogue();
  return cases;
}

std::string replaceAll(std::string text, const std::string& from, const std::string& to) {
  for (std::size_t at = text.find(from); at != std::string::npos;
       at = text.find(from, at + to.size())) {
    text.replace(at, from.size(), to);
  }
  return text;
}

// Every file below `dir` (relative paths), so that a new one shows.
std::set<std::string> listing(const fs::path& dir) {
  std::set<std::string> out;
  for (const auto& entry : fs::recursive_directory_iterator(dir)) {
    out.insert(fs::relative(entry.path(), dir).string());
  }
  return out;
}

struct Exit {
  bool exited = false;  ///< false: killed by a signal (a crash)
  int exit_code = -1;
  int signal = 0;
  std::string out, err;
};

// Runs handey-cli with exactly these arguments (no shell) in `cwd`, capturing its output into
// files of `capture_dir`.
Exit runCliIn(const std::vector<std::string>& args, const fs::path& cwd,
              const fs::path& capture_dir) {
  const std::string out_path = (capture_dir / "stdout").string();
  const std::string err_path = (capture_dir / "stderr").string();
  std::vector<std::string> argv_text = {HANDEY_CLI_PATH};
  argv_text.insert(argv_text.end(), args.begin(), args.end());
  std::vector<char*> argv;
  for (std::string& a : argv_text) argv.push_back(a.data());
  argv.push_back(nullptr);
  const pid_t pid = ::fork();
  if (pid == 0) {
    const int in = ::open("/dev/null", O_RDONLY);
    const int out = ::open(out_path.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    const int err = ::open(err_path.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    if (in < 0 || out < 0 || err < 0 || ::dup2(in, 0) < 0 || ::dup2(out, 1) < 0 ||
        ::dup2(err, 2) < 0 || ::chdir(cwd.c_str()) != 0) {
      ::_exit(127);
    }
    ::execv(argv[0], argv.data());
    ::_exit(127);
  }
  Exit run;
  int status = 0;
  if (pid < 0 || ::waitpid(pid, &status, 0) != pid) return run;
  run.exited = WIFEXITED(status);
  run.exit_code = run.exited ? WEXITSTATUS(status) : -1;
  run.signal = WIFSIGNALED(status) ? WTERMSIG(status) : 0;
  run.out = slurp(out_path);
  run.err = slurp(err_path);
  return run;
}

TEST(BadInputCatalogue, HoldsFortyCasesAndUsesEveryFileOfItsFolder) {
  const std::vector<Case>& cases = catalogue();
  ASSERT_EQ(catalogueError(), "") << (kFolder / "catalogue.json");
  EXPECT_GE(cases.size(), 40u);
  std::set<std::string> used = {"catalogue.json"};
  std::set<std::string> names;
  for (const Case& c : cases) {
    EXPECT_TRUE(names.insert(c.name).second) << "two cases named " << c.name;
    std::vector<std::string> files = c.uses;
    if (!c.generate_from.empty()) files.push_back(c.generate_from);
    if (c.generate_from.empty() && !c.file.empty()) files.push_back(c.file);
    for (const std::string& f : files) {
      EXPECT_TRUE(fs::is_regular_file(kFolder / f)) << c.name << " uses " << f << ", absent";
      used.insert(f);
    }
  }
  for (const std::string& f : listing(kFolder)) {
    EXPECT_TRUE(used.count(f)) << f << " is in " << kFolder << " but no case uses it";
  }
  // Small files only: big ones are grown at test time (sparse, so they take no disk).
  for (const auto& entry : fs::directory_iterator(kFolder)) {
    if (entry.path().filename() == "catalogue.json") continue;
    EXPECT_LE(fs::file_size(entry.path()), 8u << 10) << entry.path();
  }
}

class BadInput : public ::testing::TestWithParam<Case> {};

TEST_P(BadInput, IsRefusedWithItsMessageAndWritesNothing) {
  const Case& c = GetParam();
  const fs::path work = tempDir();     // the CLI's working folder, where --out points
  const fs::path capture = tempDir();  // its standard output and error
  std::string case_path = c.file.empty() ? "" : (kFolder / c.file).string();
  if (!c.generate_from.empty()) {
    case_path = (work / c.file).string();
    fs::copy_file(kFolder / c.generate_from, case_path);
    ASSERT_EQ(::truncate(case_path.c_str(), static_cast<off_t>(c.generate_size)), 0) << case_path;
  }
  const auto expand = [&](std::string text) {
    text = replaceAll(text, "{case}", case_path);
    text = replaceAll(text, "{dir}", kFolder.string());
    text = replaceAll(text, "{models}", (fs::path(HANDEY_SOURCE_DIR) / "models").string());
    text = replaceAll(text, "{out}", (work / "out.json").string());
    return replaceAll(text, "{tmp}", work.string());
  };
  std::vector<std::string> args;
  for (const std::string& a : c.args) args.push_back(expand(a));
  const std::string message = expand(c.message);
  // The catalogue itself: each message names the file and the field.
  EXPECT_NE(message.find(c.names), std::string::npos) << "the message does not name " << c.names;
  EXPECT_NE(message.find(c.field), std::string::npos) << "the message does not name " << c.field;

  const std::set<std::string> work_before = listing(work);
  const std::set<std::string> folder_before = listing(kFolder);
  const Exit run = runCliIn(args, work, capture);

  ASSERT_TRUE(run.exited) << "handey-cli died of signal " << run.signal << "\n" << run.err;
  EXPECT_EQ(run.exit_code, c.exit_code) << run.err;
  const std::string line = "handey-cli " + c.args.front() + ": " + message + (c.prefix ? "" : "\n");
  EXPECT_NE(("\n" + run.err).find("\n" + line), std::string::npos)
      << "expected the line\n  " << line << (c.prefix ? "...\n" : "")
      << "on standard error, got\n  " << run.err;
  EXPECT_EQ(run.out, "") << "standard output is not empty";
  EXPECT_FALSE(fs::exists(work / "out.json")) << "--out was written";
  EXPECT_EQ(listing(work), work_before) << "a file appeared in the working folder";
  EXPECT_EQ(listing(kFolder), folder_before) << "a file appeared beside the inputs";
}

INSTANTIATE_TEST_SUITE_P(Catalogue, BadInput, ::testing::ValuesIn(catalogue()),
                         [](const ::testing::TestParamInfo<Case>& info) {
                           return info.param.name;
                         });

}  // namespace
}  // namespace handey::test
