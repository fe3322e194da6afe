// `sextant view`'s command line: a port out of range or already taken, or a bind that is no
// address, is a clear error and a non-zero exit; SIGTERM stops it cleanly, clients connected.
import net from "node:net";
import WebSocket from "ws";
import { args, check, freePort, main, run, startView } from "./harness.mjs";

async function refused(argv, pattern, what) {
  const child = run("sextant view", args.sextant, ["view", "--domain", String(args.domain), ...argv]);
  const timer = setTimeout(() => child.kill("SIGKILL"), 10000);  // it serves instead of failing
  const { code } = await child.exited;
  clearTimeout(timer);
  check(code !== 0 && code !== null && pattern.test(child.output),
        `${what}: exit ${code}, "${child.output.trim()}"`);
}

await main(async () => {
  await refused(["--port", "0"], /port: 0 is not a TCP port/, "--port 0");
  await refused(["--port", "65536"], /port: 65536 is not a TCP port/, "--port 65536");
  await refused(["--bind", "localhost"], /bind: 'localhost' is not an IP address/, "--bind localhost");

  const taken = await freePort();
  const squatter = net.createServer();
  await new Promise((resolve) => squatter.listen(taken, "127.0.0.1", resolve));
  await refused(["--port", String(taken)], new RegExp(`127.0.0.1:${taken}: the port is in use`),
                "a port in use");
  squatter.close();

  const port = await freePort();
  const view = await startView(port);
  const response = await fetch(`http://127.0.0.1:${port}/`);
  check(response.status === 200, "it serves the page");
  check((await fetch(`http://127.0.0.1:${port}/nope`)).status === 404, "unknown paths are 404");
  // A client still connected when it stops: closed, no crash.
  const client = new WebSocket(`ws://127.0.0.1:${port}/`, ["foxglove.websocket.v1"]);
  const first = await new Promise((resolve, reject) => {
    client.once("message", (data) => resolve(JSON.parse(data.toString())));
    client.once("error", reject);
  });
  check(first.op === "serverInfo", "a client first gets serverInfo");
  const closed = new Promise((resolve) => client.once("close", (code) => resolve(code)));
  view.kill("SIGTERM");
  const { code } = await view.exited;
  check(code === 0, `SIGTERM stops it with exit 0, a client connected (${code})`);
  check(await closed === 1001, "the client was closed as going away (1001)");
});
