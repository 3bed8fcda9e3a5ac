#include "ocelli/server/control_app.h"

#include <filesystem>

#include "ocelli/app/pipeline_roles.h"
#include "ocelli/util/process.h"

namespace ocelli {

namespace fs = std::filesystem;

Result<std::unique_ptr<ControlApp>> ControlApp::Start(const ControlAppOptions& options) {
  std::unique_ptr<ControlApp> app(new ControlApp());
  MainBackendOptions b = options.backend;
  // The server is made after the backend, which publishes into it: a holder breaks
  // the circle and is filled before any frame can arrive (the main starts later).
  auto server_slot = std::make_shared<ControlServer*>(nullptr);
  b.publish = [server_slot](std::shared_ptr<const LiveFrame> f) {
    if (*server_slot) (*server_slot)->Publish(std::move(f));
  };
  app->backend_ = std::make_shared<MainBackend>(b);
  app->server_ = std::make_unique<ControlServer>(options.server, app->backend_);
  if (Status s = app->server_->Start(); !s.ok()) return s;
  *server_slot = app->server_.get();
  return app;
}

ControlApp::~ControlApp() {
  if (server_) server_->Stop();
}

MainHooks ControlApp::hooks() {
  MainHooks h;
  std::shared_ptr<MainBackend> b = backend_;
  h.on_started = [b](Main& main) { b->Attach(&main); };
  h.on_frame = [b](const AssembledSet& set, const TrackedSet& tracked) {
    b->OnFrame(set, tracked);
  };
  h.on_stopping = [b] { b->Detach(); };
  h.on_finished = [b](const Status& written) { b->Finished(written); };
  return h;
}

std::string DefaultWebRoot(const std::string& exe) {
  std::error_code ec;
  const fs::path dir = fs::path(exe).parent_path();
  for (const fs::path& p : {dir.parent_path() / "share" / "ocelli" / "web", dir / "web"}) {
    if (fs::exists(p / "index.html", ec)) return fs::canonical(p, ec).string();
  }
  return "";
}

Result<MainBackendOptions> BackendOptionsFor(const MainConfig& config) {
  MainBackendOptions b;
  if (!config.scenario.empty()) {
    Result<SimSetup> setup = LoadSimSetup(config.scenario, CameraStageOptions());
    if (!setup.ok()) return setup.status();
    b.rig = setup->scenario->rig;
    b.camera_stage = setup->camera;
    b.scenario = config.scenario;
    b.frame_rate_hz = setup->scenario->fps;
  } else {
    Result<Rig> r = ReadRig(config.rig_path);
    if (!r.ok()) return r.status();
    b.rig = *r;
    b.frame_rate_hz = config.main.frame_period_s > 0 ? 1.0 / config.main.frame_period_s : 30;
  }
  b.main_stage = config.main_stage;
  const std::string out = config.out_dir.empty() ? "." : config.out_dir;
  b.recordings_dir = (fs::absolute(out) / "recordings").lexically_normal().string();
  return b;
}

Result<MainBackendOptions> BackendOptionsFor(const DemoOptions& demo) {
  MainConfig config;
  config.scenario = demo.scenario;
  config.out_dir = demo.out_dir;
  Result<MainBackendOptions> b = BackendOptionsFor(config);
  if (b.ok() && demo.rate_hz > 0) b->frame_rate_hz = demo.rate_hz;
  return b;
}

namespace {

Result<ControlAppOptions> Finish(Result<MainBackendOptions> backend, const std::string& bind,
                                 int port, const std::string& web_root, std::atomic<bool>* stop) {
  if (!backend.ok()) return backend.status();
  ControlAppOptions o;
  o.backend = *backend;
  o.backend.request_stop = [stop] { *stop = true; };
  o.server.bind_address = bind;
  o.server.port = port;
  o.server.web_root = web_root.empty() ? DefaultWebRoot(SelfExecutable()) : web_root;
  return o;
}

}  // namespace

Result<ControlAppOptions> ControlAppOptionsFor(const MainConfig& config, const std::string& bind,
                                               int port, const std::string& web_root,
                                               std::atomic<bool>* stop) {
  return Finish(BackendOptionsFor(config), bind, port, web_root, stop);
}

Result<ControlAppOptions> ControlAppOptionsFor(const DemoOptions& demo, const std::string& bind,
                                               int port, const std::string& web_root,
                                               std::atomic<bool>* stop) {
  return Finish(BackendOptionsFor(demo), bind, port, web_root, stop);
}

}  // namespace ocelli
