// The page's end of the vrteach-workspace/1 socket: hello, dispatch by type, send.
// The server validates everything; this module only frames JSON.

export const SCHEMA = "vrteach-workspace/1";

export class Connection {
  constructor(token, { role = "control" } = {}) {
    this.token = token;
    this.role = role;
    this.handlers = new Map();
    this.ws = null;
  }

  /** Register a handler for a server message type ("*" gets every message). */
  on(type, handler) {
    if (!this.handlers.has(type)) this.handlers.set(type, []);
    this.handlers.get(type).push(handler);
    return this;
  }

  open() {
    const scheme = location.protocol === "https:" ? "wss" : "ws";
    const url = `${scheme}://${location.host}/ws?token=${encodeURIComponent(this.token)}`;
    this.ws = new WebSocket(url);
    this.ws.addEventListener("open", () => {
      this.send({ type: "hello", schema: SCHEMA, role: this.role });
      this.dispatch({ type: "_open" });
    });
    this.ws.addEventListener("message", (e) => this.dispatch(JSON.parse(e.data)));
    this.ws.addEventListener("close", () => this.dispatch({ type: "_closed" }));
  }

  dispatch(msg) {
    for (const h of this.handlers.get(msg.type) || []) h(msg);
    for (const h of this.handlers.get("*") || []) h(msg);
  }

  get ready() {
    return this.ws !== null && this.ws.readyState === WebSocket.OPEN;
  }

  send(obj) {
    if (this.ready) this.ws.send(JSON.stringify(obj));
  }
}
