// Roles as an attacker and as an operator meet them, on the real `campos serve` with a temporary
// SQLite file: every documented operation tried with no token, a wrong one, the viewer's and the
// operator's over real HTTP; the stream's upgrade likewise; the audit log kept in the database
// file and read back; token files re-read on SIGHUP; start-up refusals; no token ever logged.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <csignal>
#include <cstring>
#include <fstream>

#include "tests/support/campos_process.hpp"
#include "tests/support/http_client.hpp"
#include "tests/support/sqlite_query.hpp"
#include "tests/support/temp_dir.hpp"
#include "tests/support/wait_for.hpp"
#include "tests/support/ws_client.hpp"

namespace campos::testing {
namespace {

using ::testing::HasSubstr;
using ::testing::Not;

constexpr const char* kOperator = "op-7f3a9c1e52b4";
constexpr const char* kViewer = "view-2d81c0b6e9aa";

std::vector<std::pair<std::string, std::string>> Bearer(const std::string& token) {
  if (token.empty()) return {};
  return {{"Authorization", "Bearer " + token}};
}

void WriteFile(const std::string& path, const std::string& text) {
  std::ofstream(path, std::ios::trunc) << text;
}

class ServeRolesTest : public ::testing::Test {
 protected:
  void StartServer(std::vector<std::string> extra = {}) {
    WriteFile(viewer_file_, std::string(kViewer) + "\n");
    std::vector<std::string> args = {"--api-token", kOperator, "--viewer-token-file", viewer_file_};
    args.insert(args.end(), extra.begin(), extra.end());
    std::string failure;
    server_ = CamposServer::Start(db_, args, {}, &failure);
    ASSERT_NE(server_, nullptr) << failure;
  }
  int port() const { return server_->port(); }
  HttpReply Call(const std::string& method, const std::string& target, const std::string& token,
                 const std::string& body = "") {
    return Http(port(), method, target, body, Bearer(token));
  }

  TempDir dir_;
  std::string db_ = dir_.File("campos.db");
  std::string viewer_file_ = dir_.File("viewer.token");
  std::unique_ptr<CamposServer> server_;
};

TEST_F(ServeRolesTest, EveryDocumentedOperationAgainstEveryRole) {
  StartServer();
  ASSERT_EQ(Call("POST", "/api/v1/cameras", kOperator, R"({"name":"x","url":"sim://demo"})").status,
            201);
  HttpReply doc = Call("GET", "/api/v1/openapi.json", kViewer);
  ASSERT_EQ(doc.status, 200);
  const nlohmann::json paths = doc.Json()["paths"];
  int operations = 0;
  for (const auto& [path, item] : paths.items()) {
    std::string target = path;
    for (const char* name : {"{id}", "{version}"}) {
      if (auto p = target.find(name); p != std::string::npos)
        target.replace(p, std::strlen(name), "1");
    }
    for (const auto& [method, op] : item.items()) {
      if (method == "parameters") continue;
      ++operations;
      std::string upper = method;
      for (char& c : upper) c = static_cast<char>(std::toupper(static_cast<unsigned char>(c)));
      const std::string role = op.value("x-role", "");
      ASSERT_FALSE(role.empty()) << upper << " " << path;
      const std::string body = upper == "GET" ? "" : "{}";
      const std::string where = upper + " " + target;
      // The live MJPEG streams for as long as the client stays: its refusals are checked here,
      // its answer to a good token by ServeTest.
      const bool streams = path.find("live.mjpeg") != std::string::npos;
      for (const char* token : {"", "wrong-token-123"}) {
        HttpReply r = Call(upper, target, token, body);
        if (role == "open") {
          EXPECT_EQ(r.status, 200) << where;
        } else {
          EXPECT_EQ(r.status, 401) << where << " token '" << token << "': " << r.body;
          EXPECT_THAT(r.Header("www-authenticate"), HasSubstr("Bearer")) << where;
        }
      }
      if (streams) continue;
      HttpReply viewer = Call(upper, target, kViewer, body);
      EXPECT_NE(viewer.status, 401) << where;
      EXPECT_EQ(viewer.status == 403, role == "operator") << where << ": " << viewer.status;
      HttpReply op_reply = Call(upper, target, kOperator, body);
      EXPECT_NE(op_reply.status, 401) << where;
      EXPECT_NE(op_reply.status, 403) << where;
    }
  }
  EXPECT_GT(operations, 20);
}

TEST_F(ServeRolesTest, TheStreamNeedsATokenOfEitherRole) {
  StartServer();
  WsClient none(port(), "/api/v1/stream");
  EXPECT_FALSE(none.connected());
  EXPECT_EQ(none.status(), 401);
  WsClient wrong(port(), "/api/v1/stream?token=nope");
  EXPECT_EQ(wrong.status(), 401);
  WsClient viewer(port(), std::string("/api/v1/stream?token=") + kViewer);
  EXPECT_TRUE(viewer.connected()) << viewer.error();
  WsClientOptions header;
  header.headers = Bearer(kOperator);
  WsClient op(port(), "/api/v1/stream", header);
  EXPECT_TRUE(op.connected()) << op.error();
  ASSERT_TRUE(op.Read(std::chrono::seconds(10)).has_value());
}

TEST_F(ServeRolesTest, EveryMutatingRequestIsKeptInTheAuditTable) {
  StartServer();
  ASSERT_EQ(Call("POST", "/api/v1/cameras", kOperator,
                 R"({"name":"gate","url":"rtsp://admin:hunter2secret@127.0.0.1:9/x"})")
                .status,
            201);
  EXPECT_EQ(Call("DELETE", "/api/v1/cameras/1", kViewer).status, 403);
  EXPECT_EQ(Call("PATCH", "/api/v1/cameras/1", "", R"({"enabled":false})").status, 401);
  EXPECT_EQ(Call("GET", "/api/v1/cameras", kViewer).status, 200);  // reads are not kept
  EXPECT_EQ(QueryInt(db_, "SELECT count(*) FROM audit"), 3);
  EXPECT_EQ(QueryText(db_, "SELECT role || ' ' || method || ' ' || status FROM audit WHERE id = 2"),
            "viewer DELETE 403");
  EXPECT_EQ(QueryText(db_, "SELECT client FROM audit WHERE id = 1"), "127.0.0.1");
  EXPECT_THAT(QueryText(db_, "SELECT summary FROM audit WHERE id = 1"), HasSubstr("admin:***@"));
  EXPECT_EQ(QueryInt(db_, "SELECT count(*) FROM audit WHERE summary LIKE '%hunter2secret%'"), 0);

  EXPECT_EQ(Call("GET", "/api/v1/audit", kViewer).status, 403);
  HttpReply log = Call("GET", "/api/v1/audit", kOperator);
  ASSERT_EQ(log.status, 200) << log.body;
  nlohmann::json entries = log.Json()["entries"];
  ASSERT_EQ(entries.size(), 3u);
  EXPECT_EQ(entries[2]["role"], "none");
  EXPECT_EQ(entries[2]["status"], 401);
  EXPECT_EQ(entries[2]["method"], "PATCH");
  EXPECT_THAT(log.body, Not(HasSubstr("hunter2secret")));
  // Kept across a restart: it is the database's.
  server_->Stop();
  StartServer();
  EXPECT_EQ(Call("GET", "/api/v1/audit", kOperator).Json()["entries"].size(), 3u);
}

TEST_F(ServeRolesTest, TokenFilesAreReadAgainOnSighup) {
  StartServer();
  EXPECT_EQ(Call("GET", "/api/v1/cameras", kViewer).status, 200);
  WriteFile(viewer_file_, "view-rotated-0c41\n");
  ASSERT_EQ(::kill(server_->pid(), SIGHUP), 0);
  ASSERT_TRUE(server_->WaitForLog("tokens_reloaded"));
  EXPECT_EQ(Call("GET", "/api/v1/cameras", kViewer).status, 401);
  EXPECT_EQ(Call("GET", "/api/v1/cameras", "view-rotated-0c41").status, 200);
  // A file that cannot serve keeps the tokens in use, and says why.
  WriteFile(viewer_file_, kOperator);
  ASSERT_EQ(::kill(server_->pid(), SIGHUP), 0);
  ASSERT_TRUE(server_->WaitForLog("tokens_reload_failed"));
  EXPECT_THAT(server_->Log(), HasSubstr("must differ"));
  EXPECT_EQ(Call("GET", "/api/v1/cameras", "view-rotated-0c41").status, 200);
  // The service still serves, and never wrote a token to its log.
  EXPECT_EQ(Call("GET", "/healthz", "").status, 200);
  for (const char* token : {kOperator, kViewer, "view-rotated-0c41"}) {
    EXPECT_THAT(server_->Log(), Not(HasSubstr(token)));
  }
}

TEST_F(ServeRolesTest, StartUpRefusesTokensThatCannotServe) {
  WriteFile(viewer_file_, kViewer);
  RunResult viewer_alone = RunCampos(
      {"serve", "--listen", "127.0.0.1:0", "--db", db_, "--viewer-token-file", viewer_file_});
  EXPECT_EQ(viewer_alone.exit_code, 1);
  EXPECT_THAT(viewer_alone.output, HasSubstr("needs an API (operator) token"));
  RunResult twice =
      RunCampos({"serve", "--db", db_, "--api-token", "a1", "--api-token-file", viewer_file_});
  EXPECT_EQ(twice.exit_code, 2);
  EXPECT_THAT(twice.output, HasSubstr("--api-token or --api-token-file"));
  RunResult missing = RunCampos(
      {"serve", "--listen", "127.0.0.1:0", "--db", db_, "--api-token-file", dir_.File("nope")});
  EXPECT_EQ(missing.exit_code, 1);
  EXPECT_THAT(missing.output, HasSubstr("--api-token-file"));
  RunResult spaced = RunCampos({"serve", "--db", db_, "--viewer-token", "has space"});
  EXPECT_EQ(spaced.exit_code, 2);
  EXPECT_THAT(spaced.output, HasSubstr("printable ASCII"));
}

}  // namespace
}  // namespace campos::testing
