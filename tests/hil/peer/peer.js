#!/usr/bin/env node
'use strict';
// The independent CANopen peer of the hil tests: npm canopen (a CiA 301 stack spb did not
// write) on a SocketCAN interface through can_pipe (text frames on a pipe, no native addon).
//
//   node peer.js MODULES CAN_PIPE IFACE NODE_ID EDS|-
//
// MODULES is the node_modules folder with canopen (with-peer installs it), CAN_PIPE the
// can_pipe binary. With an EDS the process is CANopen device NODE_ID, its object dictionary
// from the EDS ($NODEID substituted, CiA 306), with a small CiA 402 application: the
// statusword follows the controlword, 0x6061 follows 0x6060, and in interpolated position
// mode with bit 4 set the actual position follows the 0x60C1:1 set-point. With "-" it is a
// bare node NODE_ID, only an SDO client. It reports on stdout, one line each:
//   ready | nmt STATE | boot-up | heartbeat-timeout NODE | rpdo COBID IIII:SS=HEX...
//   pdo rx|tx COBID TYPE ENTRY... (the PDOs as this stack parsed them, on NMT start)
// and answers commands read from stdin (hex numbers, raw values little-endian hex):
//   get IIII:SS                -> value IIII:SS HEX | missing IIII:SS
//   set IIII:SS HEX            -> set IIII:SS
//   upload NODE IIII:SS        -> upload NODE IIII:SS ok HEX | abort CODE | error TEXT
//   download NODE IIII:SS HEX  -> download NODE IIII:SS ok | abort CODE | error TEXT
//   heartbeat MS               -> heartbeat MS (the producer time 0x1017, as a local write)
//   emcy CODE HEX              -> emcy CODE (an EMCY with CODE and the manufacturer bytes HEX)
// It ends when stdin closes.

const fs = require('fs');
const os = require('os');
const path = require('path');
const readline = require('readline');
const { spawn } = require('child_process');

const [modules, canPipe, iface, nodeText, edsPath] = process.argv.slice(2);
if (!edsPath) {
  process.stderr.write('usage: peer.js MODULES CAN_PIPE IFACE NODE_ID EDS|-\n');
  process.exit(2);
}
const { Device, Eds, NmtState } = require(path.join(modules, 'canopen'));
const nodeId = Number(nodeText);

const hex = (n, digits) => n.toString(16).toUpperCase().padStart(digits, '0');
const say = (line) => process.stdout.write(line + '\n');
const key = (index, sub) => `${hex(index, 4)}:${hex(sub, 2)}`;

// CiA 306 $NODEID in an EDS: npm canopen loads plain numbers only.
function loadEds(file) {
  const text = fs.readFileSync(file, 'utf-8').replace(/\$NODEID\s*\+\s*(0x[0-9A-Fa-f]+|\d+)/g,
    (_, n) => '0x' + (nodeId + Number(n)).toString(16));
  const resolved = path.join(os.tmpdir(), `spb-peer-${process.pid}.eds`);
  fs.writeFileSync(resolved, text);
  const eds = Eds.fromFile(resolved);
  fs.unlinkSync(resolved);
  return eds;
}

const device = new Device({ id: nodeId, eds: edsPath === '-' ? new Eds() : loadEds(edsPath) });

// The CAN channel: can_pipe's stdout lines are received frames, its stdin takes frames to send.
const pipe = spawn(canPipe, [iface], { stdio: ['pipe', 'pipe', 'inherit'] });
pipe.on('exit', (code) => {
  process.stderr.write(`peer.js: can_pipe exited (${code})\n`);
  process.exit(1);
});
// can_pipe's first line says its socket is bound: only then does the device start (and send
// its boot-up message), so that no frame of the test's is sent before the peer can hear it.
let channelOpen = false;
readline.createInterface({ input: pipe.stdout }).on('line', (line) => {
  if (!channelOpen) {
    channelOpen = line.startsWith('open ');
    if (channelOpen) {
      device.start();
      say('ready');
    }
    return;
  }
  const [id, data] = line.split('#');
  device.receive({ id: parseInt(id, 16), data: Buffer.from(data, 'hex'), len: data.length / 2 });
});
const send = ({ id, data }) => pipe.stdin.write(`${hex(id, 3)}#${Buffer.from(data).toString('hex').toUpperCase()}\n`);
device.addListener('message', send);

function entryOf(index, sub) {
  const entry = device.eds.getEntry(index);
  if (entry === undefined) return undefined;
  return entry.subNumber > 0 ? entry[sub] : (sub === 0 ? entry : undefined);
}

// CiA 402 power state machine (IEC 61800-7-201 figure of the drive states), drive side.
const states = {
  switchOnDisabled: 0x0240, readyToSwitchOn: 0x0221, switchedOn: 0x0233,
  operationEnabled: 0x0237, quickStopActive: 0x0217, fault: 0x0208,
};
let state = 'switchOnDisabled';
let lastControlword = 0;
function driveStep() {
  if (edsPath === '-') return;
  const cw = device.getValue(0x6040);
  const mode = device.getValue(0x6060);
  if (device.getValue(0x6061) !== mode) device.setValue(0x6061, mode);
  const rising7 = (cw & 0x80) && !(lastControlword & 0x80);
  lastControlword = cw;
  const shutdown = (cw & 0x87) === 0x06, switchOn = (cw & 0x8F) === 0x07, enable = (cw & 0x8F) === 0x0F;
  const disableVoltage = (cw & 0x82) === 0x00, quickStop = (cw & 0x86) === 0x02;
  if (state === 'fault') { if (rising7) state = 'switchOnDisabled'; }
  else if (disableVoltage) state = 'switchOnDisabled';
  else if (quickStop) state = state === 'operationEnabled' ? 'quickStopActive' : 'switchOnDisabled';
  else if (shutdown) state = 'readyToSwitchOn';
  else if (switchOn && state !== 'switchOnDisabled') state = 'switchedOn';
  else if (enable && (state === 'switchedOn' || state === 'operationEnabled' || state === 'quickStopActive')) state = 'operationEnabled';
  const ipActive = state === 'operationEnabled' && mode === 7 && (cw & 0x10) !== 0;
  if (ipActive) device.setValue(0x6064, device.getValueArray(0x60C1, 1));
  device.setValue(0x6041, states[state] | (ipActive ? 0x1000 : 0));
}

if (edsPath !== '-') {
  device.eds.getEntry(0x6040).addListener('update', driveStep);
  device.eds.getEntry(0x6060).addListener('update', driveStep);
  device.pdo.addListener('pdo', (pdo) => {
    say(`rpdo ${hex(pdo.cobId, 3)} ` + pdo.dataObjects.map((o) => `${key(o.index, o.subIndex || 0)}=${o.raw.toString('hex').toUpperCase()}`).join(' '));
    driveStep();
  });
}

let previousState = null;
device.nmt.addListener('changeState', (s) => {
  say(`nmt ${s}`);
  // CiA 301 7.2.8.3.2: a node entering pre-operational from initialisation sends the boot-up
  // message (0x700 + id, 0x00). npm canopen 6.2.1 does not, so the peer application does.
  if (s === NmtState.PRE_OPERATIONAL && (previousState === null || previousState === NmtState.INITIALIZING)) {
    send({ id: 0x700 + nodeId, data: [0] });
    say('boot-up');
    state = 'switchOnDisabled';
    lastControlword = 0;
  }
  if (s === NmtState.OPERATIONAL) {
    for (const [dir, pdos] of [['rx', device.eds.getReceivePdos()], ['tx', device.eds.getTransmitPdos()]]) {
      for (const p of pdos) {
        say(`pdo ${dir} ${hex(p.cobId, 3)} ${p.transmissionType} ` +
            p.dataObjects.map((o) => hex((o.index << 16) | ((o.subIndex || 0) << 8) | (o.size * 8), 8)).join(' '));
      }
    }
  }
  previousState = s;
});
device.nmt.addListener('timeout', (id) => say(`heartbeat-timeout ${id}`));
device.nmt.addListener('reset', () => { previousState = NmtState.INITIALIZING; });

const clients = new Set();
function sdoServer(node) {
  if (!clients.has(node)) {
    device.eds.addSdoClientParameter(node, 0x600 + node, 0x580 + node);
    clients.add(node);
  }
  return node;
}
const sdoFailure = (e) => (e && typeof e.code === 'number' ? `abort ${hex(e.code >>> 0, 8)}` : `error ${e && e.message}`);
const parseKey = (text) => text.split(':').map((t) => parseInt(t, 16));

const commands = {
  get([k]) {
    const [index, sub] = parseKey(k);
    const e = entryOf(index, sub);
    say(e === undefined ? `missing ${key(index, sub)}` : `value ${key(index, sub)} ${e.raw.toString('hex').toUpperCase()}`);
  },
  set([k, value]) {
    const [index, sub] = parseKey(k);
    const e = entryOf(index, sub);
    if (e === undefined) { say(`missing ${key(index, sub)}`); return; }
    e.raw = Buffer.from(value, 'hex');
    say(`set ${key(index, sub)}`);
  },
  emcy([code, info]) {
    device.emcy.write(parseInt(code, 16), Buffer.from(info || '', 'hex'));
    say(`emcy ${code}`);
  },
  heartbeat([ms]) {
    device.eds.getEntry(0x1017).value = Number(ms);
    say(`heartbeat ${ms}`);
  },
  async upload([node, k]) {
    const [index, subIndex] = parseKey(k);
    const tag = `upload ${node} ${key(index, subIndex)}`;
    try {
      const raw = await device.sdo.upload({ deviceId: sdoServer(Number(node)), index, subIndex, timeout: 3000 });
      say(`${tag} ok ${raw.toString('hex').toUpperCase()}`);
    } catch (e) { say(`${tag} ${sdoFailure(e)}`); }
  },
  async download([node, k, value]) {
    const [index, subIndex] = parseKey(k);
    const tag = `download ${node} ${key(index, subIndex)}`;
    try {
      await device.sdo.download({ deviceId: sdoServer(Number(node)), index, subIndex, data: Buffer.from(value, 'hex'), timeout: 3000 });
      say(`${tag} ok`);
    } catch (e) { say(`${tag} ${sdoFailure(e)}`); }
  },
};
readline.createInterface({ input: process.stdin }).on('line', (line) => {
  const [name, ...args] = line.trim().split(/\s+/);
  if (!name) return;
  if (!commands[name]) { say(`error unknown command '${name}'`); return; }
  Promise.resolve(commands[name](args)).catch((e) => say(`error ${e.message}`));
}).on('close', () => { device.stop(); pipe.stdin.end(); process.exit(0); });

