// mikktspace_ref.mjs - the reference MikkTSpace tangents (npm mikktspace: the
// mikktspace.c reference, via its Rust port, compiled to WebAssembly) of the
// corners in a file, for tests/cli/test_tangents_reference.sh.
//
// Usage: node mikktspace_ref.mjs IN.bin OUT.bin
//
// Why: core/io/tangents.c is written from the algorithm's description; what
// proves it is agreement with the implementation every baker uses. This
// script does nothing but hand the corners to the reference and write its
// answer back, so that the comparison itself stays in C next to the code.
//
// IN.bin (little endian): "CMTG", int32 n (corners, a multiple of 3), then
// n*3 float32 positions, n*3 normals, n*2 texture coordinates, each corner's
// in turn (unindexed triangles, as the reference wants them).
// OUT.bin: "CMTR", int32 n, then n*4 float32: tangent xyz and w, exactly as
// generateTangents returns them (w in the reference's own convention).
// Exit status 0, or 2 with a message for a malformed input or a reference
// that returned the wrong number of values.
import { readFileSync, writeFileSync } from 'node:fs';
import { createRequire } from 'node:module';

const require = createRequire(import.meta.url);
const { generateTangents } = require('mikktspace');

function die(msg) {
    console.error(`mikktspace_ref: ${msg}`);
    process.exit(2);
}

const [inPath, outPath] = process.argv.slice(2);
if (!inPath || !outPath) die('usage: node mikktspace_ref.mjs IN.bin OUT.bin');
const buf = readFileSync(inPath);
if (buf.length < 8 || buf.toString('latin1', 0, 4) !== 'CMTG') die(`${inPath}: not a CMTG file`);
const n = buf.readInt32LE(4);
if (n < 0 || n % 3 !== 0 || buf.length !== 8 + n * 8 * 4) {
    die(`${inPath}: ${n} corners but ${buf.length} bytes`);
}
// copy out of the Buffer: its byteOffset need not be 4-aligned
const floats = new Float32Array(new Uint8Array(buf.subarray(8)).buffer);
const position = floats.slice(0, 3 * n);
const normal = floats.slice(3 * n, 6 * n);
const texcoord = floats.slice(6 * n, 8 * n);
const tangents = n > 0 ? generateTangents(position, normal, texcoord) : new Float32Array(0);
if (tangents.length !== 4 * n) die(`the reference returned ${tangents.length} values for ${n} corners`);
const out = Buffer.alloc(8 + 16 * n);
out.write('CMTR', 0, 'latin1');
out.writeInt32LE(n, 4);
Buffer.from(tangents.buffer, tangents.byteOffset, tangents.byteLength).copy(out, 8);
writeFileSync(outPath, out);
