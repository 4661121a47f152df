// A minimal WebSocket client for docker/test.sh (Node's own http and crypto; Debian's Node 18 has
// no WebSocket): node docker/ws-positions.mjs URL SECONDS COUNT [CAMERA]
// Reads the stream at URL (ws://host:port/api/v1/stream) until COUNT "positions" messages have
// carried at least one target (seen by camera id CAMERA, when given), then prints a JSON summary
// and exits 0; exits 1 when SECONDS pass first or the connection fails.
import http from 'node:http';
import crypto from 'node:crypto';

const [url, secondsArg, countArg, cameraArg] = process.argv.slice(2);
const camera = cameraArg === undefined ? undefined : Number(cameraArg);
const seconds = Number(secondsArg ?? 60);
const wanted = Number(countArg ?? 5);
const target = new URL(url);
const summary = { messages: 0, positions: 0, with_targets: 0, max_targets: 0, ids: new Set() };

function finish(code, why) {
  const out = { ...summary, ids: [...summary.ids].slice(0, 20) };
  if (why) out.error = why;
  console.log(JSON.stringify(out));
  process.exit(code);
}
setTimeout(() => finish(1, `fewer than ${wanted} positions messages with targets in ${seconds} s`),
           seconds * 1000);

const key = crypto.randomBytes(16).toString('base64');
const request = http.request({
  host: target.hostname,
  port: target.port,
  path: target.pathname + target.search,
  headers: { Connection: 'Upgrade', Upgrade: 'websocket', 'Sec-WebSocket-Version': '13',
             'Sec-WebSocket-Key': key },
});
request.on('response', (r) => finish(1, `HTTP ${r.statusCode} instead of an upgrade`));
request.on('error', (e) => finish(1, e.message));
request.on('upgrade', (response, socket, head) => {
  const accept = crypto.createHash('sha1')
    .update(key + '258EAFA5-E914-47DA-95CA-C5AB0DC85B11').digest('base64');
  if (response.headers['sec-websocket-accept'] !== accept) finish(1, 'bad Sec-WebSocket-Accept');
  let buffer = head;
  let message = [];
  socket.on('data', (chunk) => {
    buffer = Buffer.concat([buffer, chunk]);
    for (;;) {
      if (buffer.length < 2) return;
      const fin = (buffer[0] & 0x80) !== 0;
      const opcode = buffer[0] & 0x0f;
      let length = buffer[1] & 0x7f;
      let offset = 2;
      if (length === 126) {
        if (buffer.length < 4) return;
        length = buffer.readUInt16BE(2);
        offset = 4;
      } else if (length === 127) {
        if (buffer.length < 10) return;
        length = Number(buffer.readBigUInt64BE(2));
        offset = 10;
      }
      if (buffer.length < offset + length) return;
      const payload = buffer.subarray(offset, offset + length);
      buffer = buffer.subarray(offset + length);
      if (opcode === 0x8) finish(1, 'the server closed the stream');
      if (opcode !== 0x1 && opcode !== 0x0) continue;  // pings and binary frames
      message.push(payload);
      if (!fin) continue;
      const text = Buffer.concat(message).toString('utf8');
      message = [];
      summary.messages += 1;
      const m = JSON.parse(text);
      if (m.type !== 'positions') continue;
      summary.positions += 1;
      const seen = m.targets.filter((t) => camera === undefined || t.cameras.includes(camera));
      if (seen.length > 0) summary.with_targets += 1;
      summary.max_targets = Math.max(summary.max_targets, seen.length);
      for (const t of seen) {
        if (!Number.isFinite(t.x) || !Number.isFinite(t.y)) finish(1, `a target without x, y: ${text}`);
        summary.ids.add(t.id);
      }
      if (summary.with_targets >= wanted) finish(0);
    }
  });
  socket.on('error', (e) => finish(1, e.message));
});
request.end();
