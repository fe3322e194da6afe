// `sextant security`: SROS2 keystores and enclaves (as `ros2 security create_keystore` and
// `create_enclave` make them), with permissions for exactly the topics a Sextant program uses.
#include <fmt/format.h>

#include <filesystem>
#include <map>
#include <string>
#include <vector>

#include "command.h"
#include "sextant/core/error.h"
#include "sextant/dds/topics.h"
#include "sextant/security/enclave.h"
#include "sextant/security/keystore.h"

namespace sextant::cli {
namespace {

struct SecurityArguments {
  std::string keystore, name, program;
  std::vector<std::string> cameras;
  std::vector<int> domains = {0};
  security::KeystoreOptions keystore_options;
  int days = 3650;
};

// What each program reads and writes: sextantd its cameras' topics, the readers everything
// those publish, an operator (RViz's "2D Pose Estimate") the initial pose.
dds::TopicAccess AccessOf(const std::string& program, const std::vector<std::string>& cameras) {
  if (program == "sextantd") {
    return dds::TrackerTopics(cameras.empty() ? std::vector<std::string>{"sextant"} : cameras);
  }
  if (program == "echo" || program == "view" || program == "record") {
    return dds::ReaderTopics(cameras);
  }
  if (program == "operator") return dds::InitialPoseTopics();
  throw InputError(
      fmt::format("--program: '{}' is not one of sextantd, echo, view, record, operator", program));
}

// The program an enclave's name suggests (/sextant/sextantd, /robot/echo); "" when none.
std::string ProgramOf(const std::string& name) {
  const std::string last = name.substr(name.find_last_of('/') + 1);
  for (const char* program : {"sextantd", "echo", "view", "record", "operator"}) {
    if (last == program) return program;
  }
  return "";
}

void CreateEnclaveCommand(const SecurityArguments& args) {
  const std::string program = args.program.empty() ? ProgramOf(args.name) : args.program;
  if (program.empty()) {
    throw InputError(fmt::format(
        "--program: needed, since '{}' does not end in the name of a program (sextantd, echo, "
        "view, record, operator)",
        args.name));
  }
  const dds::TopicAccess access = AccessOf(program, args.cameras);
  security::EnclaveOptions options;
  options.validity_days = args.days;
  options.policy.domains = args.domains;
  options.policy.publish = access.publish;
  options.policy.subscribe = access.subscribe;
  const std::filesystem::path dir = security::CreateEnclave(args.keystore, args.name, options);
  fmt::print("enclave {} for {} in {}\n", args.name, program, dir.string());
  for (const auto& [kind, topics] :
       {std::pair{"publish", access.publish}, std::pair{"subscribe", access.subscribe}}) {
    if (!topics.empty()) fmt::print("  {}: {}\n", kind, fmt::join(topics, " "));
  }
  fmt::print("  domains: {}\n", fmt::join(args.domains, " "));
}

}  // namespace

void RegisterSecurityCommand(CLI::App& app, int* exit_code) {
  auto args = std::make_shared<SecurityArguments>();
  CLI::App* security = app.add_subcommand(
      "security", "DDS-Security keystores and enclaves, in SROS2's layout (docs/daemon.md)");
  security->require_subcommand(1);

  CLI::App* keystore = security->add_subcommand(
      "create-keystore", "make a keystore: one CA for identities and permissions, governance");
  keystore->add_option("keystore", args->keystore, "the new keystore's folder")->required();
  keystore->add_option("--ca-name", args->keystore_options.ca_name, "the CA's common name")
      ->capture_default_str();
  keystore->add_option("--days", args->keystore_options.validity_days, "the CA's validity")
      ->capture_default_str();
  OnRun(keystore, exit_code, [args] {
    security::CreateKeystore(args->keystore, args->keystore_options);
    fmt::print("keystore {}: public/ca.cert.pem, private/ca.key.pem, enclaves/governance.p7s\n",
               args->keystore);
  });

  CLI::App* enclave = security->add_subcommand(
      "create-enclave", "make an enclave: a key, a certificate and permissions for one program");
  enclave->add_option("keystore", args->keystore, "the keystore's folder")->required();
  enclave->add_option("name", args->name, "the enclave's name, e.g. /sextant/sextantd")->required();
  enclave->add_option("--program", args->program,
                      "sextantd, echo, view, record or operator (sets initial poses); default: "
                      "the name's last part");
  enclave->add_option("--camera", args->cameras,
                      "a camera (or rig) the program tracks or reads; repeated. Default: "
                      "sextantd 'sextant', the readers every camera");
  enclave->add_option("--domain", args->domains, "a DDS domain it may join; repeated")
      ->capture_default_str();
  enclave->add_option("--days", args->days, "validity of its certificate and permissions")
      ->capture_default_str();
  OnRun(enclave, exit_code, [args] { CreateEnclaveCommand(*args); });

  CLI::App* check = security->add_subcommand(
      "check", "check an enclave's files as sextantd does before it starts");
  check->add_option("enclave", args->name, "an enclave folder")->required();
  OnRun(check, exit_code, [args] {
    std::error_code error;
    if (!std::filesystem::is_directory(args->name, error)) {
      ThrowInputError(args->name, "no such enclave folder");
    }
    security::CheckEnclave(security::EnclaveFilesIn(args->name));
    fmt::print("enclave {}: certificate, key, governance and permissions are valid\n", args->name);
  });
}

}  // namespace sextant::cli
