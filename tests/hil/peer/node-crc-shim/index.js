'use strict';
// Stand-in for node-crc's crc(bits, reflect, poly, init, xorout, ...rest, data): canopen
// 6.x calls only crc(16, false, 0x1021, 0, 0, 0, 0, 0, data) for the CRC of SDO block
// transfers (CiA 301 7.2.4.3.16: CRC-16-CCITT, polynomial x^16 + x^12 + x^5 + 1, initial
// value 0, not reflected). The native module needs a compiler at install time; this does not.
// Any other parameter set throws, so a new use in canopen cannot go unnoticed.

function crc(bits, reflect, poly, init, xorout, ...rest) {
  const data = rest[rest.length - 1];
  if (bits !== 16 || reflect || poly !== 0x1021 || init !== 0 || xorout !== 0 || !Buffer.isBuffer(data))
    throw new Error('node-crc shim: only crc(16, false, 0x1021, 0, 0, ..., Buffer) is provided');
  let value = 0;
  for (const byte of data) {
    value ^= byte << 8;
    for (let bit = 0; bit < 8; ++bit)
      value = (value & 0x8000) ? ((value << 1) ^ 0x1021) & 0xFFFF : (value << 1) & 0xFFFF;
  }
  const out = Buffer.alloc(2);
  out.writeUInt16BE(value);
  return out;
}

module.exports = { crc };
