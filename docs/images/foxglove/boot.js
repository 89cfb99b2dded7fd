// Boots @foxglove/studio-base's App with the layout in layout.json, in memory, on the ?ds= deep link.
class MemoryConfiguration {
  constructor(values) { this.values = values; }
  get(key) { return this.values[key]; }
  async set(key, value) { this.values[key] = value; }
  addChangeListener() {}
  removeChangeListener() {}
}
class MemoryLayouts {
  constructor(layouts) { this.byNamespace = { local: layouts }; }
  async list(ns) { return this.byNamespace[ns] ?? []; }
  async get(ns, id) { return (this.byNamespace[ns] ?? []).find((l) => l.id === id); }
  async put(ns, layout) {
    const rest = (this.byNamespace[ns] ?? []).filter((l) => l.id !== layout.id);
    this.byNamespace[ns] = [...rest, layout];
    return layout;
  }
  async delete(ns, id) { this.byNamespace[ns] = (this.byNamespace[ns] ?? []).filter((l) => l.id !== id); }
  async importLayouts() {}
  async migrateUnnamespacedLayouts() {}
}
// Studio 1.48 predates two of the layout's 3D settings and reads its own names for them: the URDF from the
// /robot_description topic is a topic entry (the URDF layer's topic source came later), and the frames' axes
// are hidden by their size (the one switch for all of them came later).
function olderNames(layout) {
  for (const [id, config] of Object.entries(layout.configById)) {
    if (id.startsWith("3D!")) {
      config.topics = { ...config.topics, "/robot_description": { visible: true } };
      config.scene = { ...config.scene, transforms: { ...config.scene?.transforms, axisScale: 0.001, lineWidth: 0.001 } };
    }
  }
  return layout;
}
async function boot() {
  const data = olderNames(await (await fetch("layout.json")).json());
  const layout = { id: "mulebot-live", name: "mulebot live", permission: "CREATOR_WRITE",
    baseline: { data, savedAt: new Date().toISOString() }, working: undefined, syncInfo: undefined };
  localStorage.setItem("studio.profile-data", JSON.stringify({ currentLayoutId: "mulebot-live" }));
  await initI18n();
  const app = React.createElement(App, {
    deepLinks: [window.location.href],
    dataSources: [new FoxgloveWebSocketDataSourceFactory()],
    appConfiguration: new MemoryConfiguration({ "colorScheme": "light", "telemetry.telemetryEnabled": false,
      "telemetry.crashReportingEnabled": false, "launchDefault": "web" }),
    layoutStorage: new MemoryLayouts([layout]),
    extensionLoaders: [],
    enableGlobalCss: true,
  });
  ReactDOM.render(app, document.getElementById("root"));
}
boot().catch((e) => { document.body.innerText = "boot failed: " + e; console.error(e); });
