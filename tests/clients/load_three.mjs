// load_three.mjs - load a circlemapd glTF result with three.js's GLTFLoader
// in Node and check that a real client finds the UVs and everything else.
//
// Usage: node load_three.mjs --input IN --result OUT [--mesh M] [--primitive P]
//                            [--normalized] [--flipped N] [--atlas]
//
// Why: the validator (validate_gltf.mjs) proves a result is valid glTF; this
// proves that a widely used loader reads it as meant. Both the uploaded
// file (IN) and the daemon's result (OUT, .glb or .gltf) are parsed from
// their bytes with GLTFLoader.parse (no browser, no network: buffers are
// data: URIs or the GLB BIN chunk), and compared:
//   - the parameterized primitive (mesh M, primitive P; by default the
//     document's only triangle primitive) has a new "uv" (TEXCOORD_0)
//     attribute: two components, one per vertex (count = position count),
//     finite, spanning a non-degenerate rectangle, inside [0,1] with
//     --normalized; its triangles all have the same orientation in UV,
//     except for exactly N flipped ones with --flipped N (the server's
//     own quality.flipped_faces for the job);
//   - every attribute the input primitive had is still there with the same
//     values (the input's own "uv" moved to "uv1", ..., where the server
//     moves an existing TEXCOORD_0), and so are its triangles; extra
//     vertices (ear splits) may only be appended;
//   - every other primitive is unchanged: attributes, values and indices;
//   - the scene graph is unchanged: node names, types, local matrices,
//     extras (userData of nodes, meshes, primitives and materials),
//     children, mesh materials, texture image bytes and
//     the channel each texture reads (moved with the old TEXCOORD_0);
//     animations keep their names and tracks.
// With --atlas the result is a multi-chart atlas (circlemap_atlas.h), whose
// primitives are split along the seams: the mapped primitives (mesh M
// primitive P, or without --mesh every triangle primitive of the input: a
// whole scene in one atlas) must then have a uv with one value per vertex,
// all inside [0,1]^2, and every triangle counter-clockwise in uv (no
// mirrored chart), and keep every attribute the input had (same item
// size); their values and vertex order are not compared (the seams split
// vertices, unused ones are dropped). Every other primitive and the scene
// graph are checked as above.
// Output: one summary line per file; problems on their own lines. Exit
// status 0 when every check passes, 1 otherwise, 2 on a usage error.
//
// Node needs no DOM for this: `self` is aliased to globalThis (GLTFLoader
// reads self.URL), ProgressEvent gets a small stand-in (FileLoader reports
// progress with it), TextDecoder, Blob and fetch (which reads data: URIs)
// are Node's own, and images are not decoded: a loader plugin hands each
// texture its encoded bytes instead (decoding needs a canvas, and the
// bytes are what the server must keep).
import { readFileSync } from 'node:fs';
import { Texture } from 'three';
import { GLTFLoader } from 'three/examples/jsm/loaders/GLTFLoader.js';

if (typeof globalThis.self === 'undefined') globalThis.self = globalThis;
if (typeof globalThis.ProgressEvent === 'undefined') {
    // FileLoader reports download progress with it; Node has Event only
    globalThis.ProgressEvent = class ProgressEvent extends Event {
        constructor(type, init = {}) {
            super(type);
            this.lengthComputable = !!init.lengthComputable;
            this.loaded = init.loaded ?? 0;
            this.total = init.total ?? 0;
        }
    };
}

const MODE_TRIANGLES = new Set([4, 5, 6, undefined]);

function usage(msg) {
    if (msg) console.error(`load_three: ${msg}`);
    console.error('usage: node load_three.mjs --input IN --result OUT [--mesh M] [--primitive P] [--normalized] [--flipped N] [--atlas]');
    process.exit(2);
}

function parseArgs(argv) {
    const o = { mesh: null, primitive: 0, normalized: false, flipped: null, atlas: false };
    for (let i = 0; i < argv.length; i++) {
        const a = argv[i], v = argv[i + 1];
        if (a === '--input') { o.input = v; i++; }
        else if (a === '--result') { o.result = v; i++; }
        else if (a === '--mesh') { o.mesh = Number(v); i++; }
        else if (a === '--primitive') { o.primitive = Number(v); i++; }
        else if (a === '--flipped') { o.flipped = Number(v); i++; }
        else if (a === '--normalized') o.normalized = true;
        else if (a === '--atlas') o.atlas = true;
        else usage(`unknown argument ${a}`);
    }
    if (!o.input || !o.result) usage('--input and --result are needed');
    for (const k of ['mesh', 'primitive', 'flipped'])
        if (o[k] !== null && !(Number.isInteger(o[k]) && o[k] >= 0)) usage(`--${k} needs a whole number`);
    return o;
}

// The glTF JSON of a .glb or .gltf (to find the triangle primitives).
function gltfJson(bytes) {
    if (bytes.length >= 20 && bytes.toString('latin1', 0, 4) === 'glTF') {
        const len = bytes.readUInt32LE(12);
        return JSON.parse(bytes.toString('utf8', 20, 20 + len));
    }
    return JSON.parse(bytes.toString('utf8'));
}

// Textures as their encoded image bytes (see the header), kept per image
// source: GLTFLoader clones a texture whose uv channel differs from the
// one it cached, and a clone shares the source but not typed arrays in
// userData (copied through JSON).
const encoded = new WeakMap(); // Source -> Uint8Array, or the external URI

class EncodedTextures {
    constructor(parser) {
        this.parser = parser;
        this.name = 'circlemap_encoded_textures';
    }

    loadTexture(textureIndex) {
        const parser = this.parser, json = parser.json;
        const def = json.textures[textureIndex];
        const image = json.images?.[def.source];
        if (!image) return null;
        let bytes;
        if (image.bufferView !== undefined) {
            bytes = parser.getDependency('bufferView', image.bufferView).then((b) => new Uint8Array(b));
        } else if (typeof image.uri === 'string' && image.uri.startsWith('data:')) {
            bytes = fetch(image.uri).then((r) => r.arrayBuffer()).then((b) => new Uint8Array(b));
        } else {
            bytes = Promise.resolve(null); // an external image: kept as a URI, never opened
        }
        return bytes.then((b) => {
            const t = new Texture();
            t.name = def.name || image.name || '';
            encoded.set(t.source, b ?? image.uri);
            t.flipY = false;
            parser.associations.set(t, { textures: textureIndex });
            return t;
        });
    }
}

async function load(path) {
    const bytes = readFileSync(path);
    const loader = new GLTFLoader();
    loader.register((parser) => new EncodedTextures(parser));
    const ab = bytes.buffer.slice(bytes.byteOffset, bytes.byteOffset + bytes.byteLength);
    const gltf = await new Promise((resolve, reject) => loader.parse(ab, '', resolve, reject));
    return { gltf, json: gltfJson(bytes) };
}

let problems = 0;
function problem(file, msg) {
    problems++;
    console.log(`  FAIL ${file}: ${msg}`);
}

// Every Object3D of the scene in traversal order, with its mesh/primitive.
function objects(gltf) {
    const out = [];
    gltf.scene.traverse((o) => out.push(o));
    return out;
}

function assoc(gltf, o) {
    return gltf.parser.associations.get(o) ?? {};
}

function sameArray(a, b, n) {
    for (let i = 0; i < n; i++) if (a[i] !== b[i] && !(Number.isNaN(a[i]) && Number.isNaN(b[i]))) return false;
    return true;
}

// The attribute's values as a flat typed array (interleaved or not).
function values(attr) {
    if (!attr.isInterleavedBufferAttribute && attr.array.length === attr.count * attr.itemSize) return attr.array;
    const out = new Float64Array(attr.count * attr.itemSize);
    for (let i = 0; i < attr.count; i++)
        for (let c = 0; c < attr.itemSize; c++) out[i * attr.itemSize + c] = attr.getComponent(i, c);
    return out;
}

function triangles(geom) {
    const n = geom.index ? geom.index.count : geom.attributes.position.count;
    const idx = (k) => (geom.index ? geom.index.getX(k) : k);
    const t = [];
    for (let k = 0; k + 2 < n; k += 3) t.push([idx(k), idx(k + 1), idx(k + 2)]);
    return t;
}

function stableJson(v) {
    return JSON.stringify(v, (k, x) =>
        x && typeof x === 'object' && !Array.isArray(x) ? Object.fromEntries(Object.entries(x).sort()) : x);
}

// The UV checks of the parameterized primitive's geometry.
function checkUvs(file, geom, opt) {
    const uv = geom.attributes.uv, pos = geom.attributes.position;
    if (!uv) {
        problem(file, 'the parameterized primitive has no uv (TEXCOORD_0) attribute');
        return null;
    }
    if (uv.itemSize !== 2) problem(file, `uv has ${uv.itemSize} components, not 2`);
    if (uv.count !== pos.count) problem(file, `uv has ${uv.count} values for ${pos.count} vertices`);
    const v = values(uv);
    let umin = Infinity, umax = -Infinity, vmin = Infinity, vmax = -Infinity, bad = 0;
    for (let i = 0; i < uv.count; i++) {
        const u = v[2 * i], w = v[2 * i + 1];
        if (!Number.isFinite(u) || !Number.isFinite(w)) { bad++; continue; }
        umin = Math.min(umin, u); umax = Math.max(umax, u);
        vmin = Math.min(vmin, w); vmax = Math.max(vmax, w);
    }
    if (bad) problem(file, `${bad} uv values are not finite`);
    if (!(umax - umin > 0 && vmax - vmin > 0))
        problem(file, `the uv values span [${umin}, ${umax}] x [${vmin}, ${vmax}]: no area`);
    const eps = 1e-6;
    if (opt.normalized && (umin < -eps || vmin < -eps || umax > 1 + eps || vmax > 1 + eps))
        problem(file, `normalize was asked for but the uvs span [${umin}, ${umax}] x [${vmin}, ${vmax}]`);
    // orientation: the sign of each triangle's uv area against the majority
    let pos_ = 0, neg = 0, zero = 0;
    for (const [a, b, c] of triangles(geom)) {
        const ar = (v[2 * b] - v[2 * a]) * (v[2 * c + 1] - v[2 * a + 1]) -
                   (v[2 * c] - v[2 * a]) * (v[2 * b + 1] - v[2 * a + 1]);
        if (ar > 0) pos_++; else if (ar < 0) neg++; else zero++;
    }
    const flipped = Math.min(pos_, neg);
    if (opt.atlas && (neg > 0 || zero > 0))
        problem(file, `${neg} clockwise and ${zero} zero-area triangles in uv (an atlas has every chart counter-clockwise)`);
    if (opt.flipped !== null && flipped !== opt.flipped)
        problem(file, `${flipped} triangles are flipped in uv, the server reported ${opt.flipped}`);
    return { count: uv.count, umin, umax, vmin, vmax, tris: pos_ + neg + zero, flipped, zero };
}

async function main() {
    const opt = parseArgs(process.argv.slice(2));
    const f = opt.result;
    let inp, res;
    try {
        inp = await load(opt.input);
    } catch (e) {
        problem(opt.input, `GLTFLoader cannot load the input: ${e?.message ?? e}`);
        return 1;
    }
    try {
        res = await load(f);
    } catch (e) {
        problem(f, `GLTFLoader cannot load the result: ${e?.message ?? e}`);
        return 1;
    }
    // which primitive was parameterized (an atlas without --mesh: all of them)
    const scene = opt.atlas && opt.mesh === null;
    if (opt.atlas) opt.normalized = true; // an atlas is inside [0,1]^2
    if (scene) {
        // every triangle primitive of the input
    } else if (opt.mesh === null) {
        const tri = [];
        (inp.json.meshes ?? []).forEach((m, mi) =>
            m.primitives.forEach((p, pi) => MODE_TRIANGLES.has(p.mode) && tri.push([mi, pi])));
        if (tri.length !== 1) {
            problem(f, `the input has ${tri.length} triangle primitives: say which with --mesh and --primitive`);
            return 1;
        }
        [opt.mesh, opt.primitive] = tri[0];
    }
    const triangle = (a) => MODE_TRIANGLES.has(inp.json.meshes?.[a.meshes]?.primitives?.[a.primitives]?.mode);
    const target = (a) => scene ? triangle(a) : a.meshes === opt.mesh && a.primitives === opt.primitive;
    let uvTotal = 0;

    const io = objects(inp.gltf), ro = objects(res.gltf);
    if (io.length !== ro.length) problem(f, `the scene has ${ro.length} objects, the input's ${io.length}`);
    let uvInfo = null, found = 0, compared = 0;
    const n = Math.min(io.length, ro.length);
    for (let k = 0; k < n; k++) {
        const a = io[k], b = ro[k];
        const where = `object ${k} ("${a.name}")`;
        if (a.type !== b.type || a.name !== b.name) {
            problem(f, `${where}: is ${b.type} "${b.name}", the input's ${a.type} "${a.name}"`);
            continue;
        }
        if (!sameArray(a.matrix.elements, b.matrix.elements, 16)) problem(f, `${where}: its transform changed`);
        if (stableJson(a.userData) !== stableJson(b.userData)) problem(f, `${where}: its extras changed`);
        if (a.children.length !== b.children.length) problem(f, `${where}: its children changed`);
        if (!a.isMesh && !a.isLine && !a.isPoints) continue;
        const aa = assoc(inp.gltf, a), ba = assoc(res.gltf, b);
        if (aa.meshes !== ba.meshes || aa.primitives !== ba.primitives) {
            problem(f, `${where}: is mesh ${ba.meshes} primitive ${ba.primitives}, the input's ${aa.meshes} ${aa.primitives}`);
            continue;
        }
        compared++;
        const ga = a.geometry, gb = b.geometry;
        const isTarget = target(aa);
        // attribute names of the input -> of the result (the old uv moves up)
        const rename = {};
        for (const name of Object.keys(ga.attributes)) rename[name] = name;
        if (isTarget && opt.atlas) {
            found++;
            const info = checkUvs(f, gb, opt);
            if (info) { uvInfo = info; uvTotal += info.count; }
            for (const name of Object.keys(ga.attributes)) {
                if (/^uv\d*$/.test(name)) continue; // moved up: checked by the validator and gltf_atlas_check
                const y = gb.attributes[name];
                if (!y) problem(f, `${where}: lost its ${name} attribute`);
                else if (y.itemSize !== ga.attributes[name].itemSize) problem(f, `${where}: its ${name} changed its item size`);
                else if (y.count !== gb.attributes.position.count) problem(f, `${where}: ${name} has ${y.count} values for ${gb.attributes.position.count} vertices`);
            }
            continue;
        }
        if (isTarget) {
            found++;
            const info = checkUvs(f, gb, opt);
            if (info) uvInfo = info;
            // where the input's uv went: the first uvN of the result equal to it
            for (const name of Object.keys(ga.attributes).filter((x) => /^uv\d*$/.test(x))) {
                const src = values(ga.attributes[name]);
                const dst = Object.keys(gb.attributes).find((x) => /^uv\d+$/.test(x) && gb.attributes[x].count >= ga.attributes[name].count &&
                    sameArray(values(gb.attributes[x]), src, src.length));
                if (!dst) problem(f, `${where}: the input's ${name} is no longer in the result`);
                else rename[name] = dst;
            }
        } else if (stableJson(Object.keys(ga.attributes).sort()) !== stableJson(Object.keys(gb.attributes).sort())) {
            problem(f, `${where}: attributes ${Object.keys(gb.attributes)} instead of ${Object.keys(ga.attributes)}`);
        }
        const nin = ga.attributes.position.count, grew = gb.attributes.position.count - nin;
        if (grew < 0 || (!isTarget && grew !== 0)) problem(f, `${where}: ${gb.attributes.position.count} vertices, the input has ${nin}`);
        for (const [name, to] of Object.entries(rename)) {
            if (isTarget && /^uv\d*$/.test(name)) continue; // checked above
            const x = ga.attributes[name], y = gb.attributes[to];
            if (!y) { problem(f, `${where}: lost its ${name} attribute`); continue; }
            if (x.itemSize !== y.itemSize || !sameArray(values(x), values(y), x.count * x.itemSize))
                problem(f, `${where}: its ${name} values changed`);
        }
        // triangles (strips and fans come as triangle lists from three)
        if (grew === 0) {
            const ta = triangles(ga), tb = triangles(gb);
            if (ta.length !== tb.length || !ta.every((t, i) => sameArray(t, tb[i], 3)))
                problem(f, `${where}: its triangles changed (${tb.length}, the input's ${ta.length})`);
        }
        if (stableJson(ga.userData) !== stableJson(gb.userData)) problem(f, `${where}: the primitive's extras changed`);
        // morph targets
        if (stableJson(Object.keys(ga.morphAttributes)) !== stableJson(Object.keys(gb.morphAttributes)))
            problem(f, `${where}: its morph targets changed`);
        // material, its textures and the uv channel each one reads
        const ma = a.material, mb = b.material;
        if (ma.type !== mb.type || ma.name !== mb.name) problem(f, `${where}: material ${mb.type} "${mb.name}", the input's ${ma.type} "${ma.name}"`);
        else if (stableJson(ma.userData) !== stableJson(mb.userData)) problem(f, `${where}: the material's extras changed`);
        for (const key of Object.keys(ma)) {
            const ta = ma[key];
            if (!ta || !ta.isTexture) continue;
            const tb = mb[key];
            if (!tb || !tb.isTexture) { problem(f, `${where}: the material lost its ${key}`); continue; }
            const ia = encoded.get(ta.source), ib = encoded.get(tb.source);
            if (ia === undefined || ib === undefined) problem(f, `${where}: the ${key} has no image`);
            else if (typeof ia === 'string' ? ia !== ib : !(ib instanceof Uint8Array) || ia.length !== ib.length || !sameArray(ia, ib, ia.length))
                problem(f, `${where}: the image of its ${key} changed`);
            const from = ta.channel === 0 ? 'uv' : `uv${ta.channel}`;
            const want = rename[from] ?? from, got = tb.channel === 0 ? 'uv' : `uv${tb.channel}`;
            if (got !== want) problem(f, `${where}: its ${key} reads ${got}, it should read ${want} (the input's ${from})`);
        }
    }
    if (found === 0) problem(f, scene ? 'no object shows a triangle primitive' : `no object shows mesh ${opt.mesh} primitive ${opt.primitive}`);
    const an = inp.gltf.animations, bn = res.gltf.animations;
    if (an.length !== bn.length || an.some((x, i) => x.name !== bn[i].name || x.tracks.length !== bn[i].tracks.length))
        problem(f, `the animations changed (${bn.length}, the input's ${an.length})`);
    const u = uvInfo;
    console.log(`load_three: ${f}: ` + (scene ? `atlas of ${found} drawn triangle primitives, ${uvTotal} uvs; last` : `mesh ${opt.mesh} primitive ${opt.primitive}`) +
        (u ? `: ${u.count} uvs in [${u.umin.toPrecision(4)}, ${u.umax.toPrecision(4)}] x [${u.vmin.toPrecision(4)}, ${u.vmax.toPrecision(4)}],` +
             ` ${u.tris} triangles, ${u.flipped} flipped, ${u.zero} with zero uv area` : ': no uvs') +
        `; ${ro.length} objects, ${compared} drawables compared with the input, ${bn.length} animations` +
        (problems ? `; ${problems} problems` : '; all checks passed'));
    return problems ? 1 : 0;
}

// three.js warns on the console for things a browser would do (e.g.
// unknown extensions); keep those, but make a thrown error a failure.
main().then((rc) => process.exit(rc), (e) => {
    console.log(`  FAIL ${process.argv.slice(2).join(' ')}: ${e?.stack ?? e}`);
    process.exit(1);
});
