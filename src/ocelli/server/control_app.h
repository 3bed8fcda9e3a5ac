// The control app around a run of the main: a ControlServer over a MainBackend, and the
// hooks that connect them to RunMain / RunDemo (cluster/run.h). What `ocelli main` and
// `ocelli demo` start unless told --headless.
#pragma once

#include <atomic>
#include <memory>
#include <string>

#include "ocelli/app/cluster_run.h"
#include "ocelli/server/control_server.h"
#include "ocelli/server/main_backend.h"

namespace ocelli {

struct ControlAppOptions {
  ControlServerOptions server;  // bind address, port, web root, token
  MainBackendOptions backend;   // rig, rates, recordings folder, scenario
};

class ControlApp {
 public:
  // Starts the server (the backend waits for the main: the hooks attach it).
  static Result<std::unique_ptr<ControlApp>> Start(const ControlAppOptions& options);
  ~ControlApp();

  MainHooks hooks();
  std::string url() const { return server_->url(); }
  const ControlServer& server() const { return *server_; }

 private:
  ControlApp() = default;
  std::shared_ptr<MainBackend> backend_;
  std::unique_ptr<ControlServer> server_;
};

// The options for a command's flags: --bind, --port, --web-root ("" = DefaultWebRoot of
// this executable); POST /api/run stop sets *stop.
Result<ControlAppOptions> ControlAppOptionsFor(const MainConfig& config, const std::string& bind,
                                               int port, const std::string& web_root,
                                               std::atomic<bool>* stop);
Result<ControlAppOptions> ControlAppOptionsFor(const DemoOptions& demo, const std::string& bind,
                                               int port, const std::string& web_root,
                                               std::atomic<bool>* stop);

// The built page next to the executable: <dir of exe>/../share/ocelli/web (where
// `make build` puts it in the build folder), or "" if there is none.
std::string DefaultWebRoot(const std::string& exe);

// The backend's options for a main config (its rig or scenario, its out folder).
Result<MainBackendOptions> BackendOptionsFor(const MainConfig& config);
// ... and for `ocelli demo` (its scenario; `demo.out_dir` must be set).
Result<MainBackendOptions> BackendOptionsFor(const DemoOptions& demo);

}  // namespace ocelli
