// check_responses.mjs - check recorded HTTP exchanges against the OpenAPI
// document: does the daemon really answer as api/openapi.json says?
//
// Usage: node check_responses.mjs OPENAPI.json RECORDS_DIR
//
// Why: the document is written by hand in api/openapi.c; a linter proves it
// is a valid OpenAPI document, not that it describes the server. The
// integration test (tests/integration/test_openapi_conformance.sh) makes
// real requests and records each one in RECORDS_DIR as NNN.json
// ({"method", "url", "note"}), NNN.headers (curl -D) and NNN.body. For each:
//   - the path matches a documented path template and the method is an
//     operation of it; a 405 must list in Allow exactly the documented
//     methods of that path;
//   - the status code is one of the operation's documented responses;
//   - every response header the API defines (X-Request-Id, ETag, Location,
//     Retry-After, Preference-Applied, ...) that was sent is documented for
//     that response, and its value fits the header's schema;
//   - a body is sent only with a documented media type, and a JSON body
//     (application/json, application/problem+json) validates against the
//     documented schema (Ajv, JSON Schema 2020-12 as OpenAPI 3.1 uses it,
//     with formats such as date-time checked), and has no member that its
//     schema does not name (JSON Schema would allow one; here it means the
//     document misses something the server sends).
// Output: one line per problem, and a summary line "check_responses: N
// exchanges, S distinct (operation, status) pairs, P problems". Exit 0 with
// no problem, 1 otherwise, 2 on a usage error.
import { readFileSync, readdirSync } from 'node:fs';
import { join } from 'node:path';
import Ajv2020 from 'ajv/dist/2020.js';
import addFormats from 'ajv-formats';

const [docPath, dir] = process.argv.slice(2);
if (!docPath || !dir) {
    console.error('usage: node check_responses.mjs OPENAPI.json RECORDS_DIR');
    process.exit(2);
}
const doc = JSON.parse(readFileSync(docPath, 'utf8'));

// The headers this API defines; standard ones (Date, Content-Length, ...)
// are HTTP's business. Content-Type is checked through "content".
const API_HEADERS = ['x-request-id', 'location', 'etag', 'cache-control', 'retry-after', 'allow',
    'preference-applied', 'idempotent-replayed', 'www-authenticate', 'content-disposition'];
const METHODS = ['get', 'head', 'post', 'put', 'delete', 'patch', 'options', 'trace'];

const ajv = new Ajv2020({ strict: false, allErrors: true });
addFormats(ajv);
ajv.addSchema(doc, 'openapi.json');

function deref(x) {
    while (x && x.$ref) {
        const parts = x.$ref.replace(/^#\//, '').split('/').map((p) => p.replace(/~1/g, '/').replace(/~0/g, '~'));
        x = parts.reduce((o, k) => o?.[k], doc);
    }
    return x;
}

// A schema to validate with: a $ref into the document, or an inline one
// reached through its JSON pointer (so that its own $refs resolve).
const validators = new Map();
function validator(pointer) {
    if (!validators.has(pointer)) validators.set(pointer, ajv.compile({ $ref: `openapi.json#${pointer}` }));
    return validators.get(pointer);
}
const esc = (k) => k.replace(/~/g, '~0').replace(/\//g, '~1');

const templates = Object.keys(doc.paths).map((t) => ({
    t, re: new RegExp('^' + t.replace(/[.]/g, '\\.').replace(/\{[^}]+\}/g, '[^/]+') + '$'),
}));

function lastHeaders(text) {
    // curl -D writes every response of the exchange (100 Continue first)
    const blocks = text.split(/\r?\n\r?\n/).filter((b) => /^HTTP\//.test(b));
    const lines = (blocks.at(-1) ?? '').split(/\r?\n/);
    const status = Number(lines[0]?.split(' ')[1]);
    const headers = {};
    for (const l of lines.slice(1)) {
        const i = l.indexOf(':');
        if (i > 0) headers[l.slice(0, i).trim().toLowerCase()] = l.slice(i + 1).trim();
    }
    return { status, headers };
}

// Members of a JSON value that its schema does not name: JSON Schema
// allows them unless additionalProperties says otherwise, but here they
// mean the document is missing something the server sends. Of a oneOf or
// anyOf, the $ref branches the value does not validate against name
// nothing: two alternatives may share a member name with different
// contents (Stats and AtlasStats both have "input"), and the value is
// described by the one it is.
function undocumented(schema, v, where, out) {
    const s = deref(schema);
    if (!s || typeof s !== 'object') return;
    const fits = (b) => !b.$ref || validator(b.$ref.replace(/^#/, ''))(v);
    const subs = [s, ...['allOf', 'oneOf', 'anyOf'].flatMap((k) =>
        (s[k] ?? []).filter((b) => k === 'allOf' || fits(b)).map(deref))];
    if (Array.isArray(v)) {
        for (const x of subs) if (x.items) v.forEach((e, i) => undocumented(x.items, e, `${where}/${i}`, out));
        return;
    }
    if (!v || typeof v !== 'object') return;
    const props = {};
    let open = false;
    for (const x of subs) {
        Object.assign(props, x.properties ?? {});
        if (x.additionalProperties !== undefined && x.additionalProperties !== false) open = true;
    }
    if (Object.keys(props).length === 0) return; // a free-form object
    for (const [k, x] of Object.entries(v)) {
        if (props[k]) undocumented(props[k], x, `${where}/${k}`, out);
        else if (!open) out.push(`${where}/${k}`);
    }
}

let problems = 0, exchanges = 0;
const seen = new Set();
function problem(rec, msg) {
    problems++;
    console.log(`  FAIL ${rec.method} ${rec.url}${rec.note ? ` (${rec.note})` : ''}: ${msg}`);
}

for (const name of readdirSync(dir).filter((f) => f.endsWith('.json')).sort()) {
    const base = join(dir, name.replace(/\.json$/, ''));
    const rec = JSON.parse(readFileSync(`${base}.json`, 'utf8'));
    const { status, headers } = lastHeaders(readFileSync(`${base}.headers`, 'utf8'));
    const body = readFileSync(`${base}.body`);
    exchanges++;
    const path = new URL(rec.url, 'http://x').pathname;
    const tpl = templates.find((x) => x.re.test(path));
    if (!tpl) { problem(rec, `no documented path matches ${path}`); continue; }
    const item = doc.paths[tpl.t];
    const method = rec.method.toLowerCase();
    const documented = METHODS.filter((m) => item[m]);
    if (status === 405 && headers.allow) {
        const allow = headers.allow.split(',').map((m) => m.trim().toLowerCase()).sort();
        if (allow.join() !== [...documented].sort().join())
            problem(rec, `Allow: ${headers.allow}, the document has ${documented.join(', ')}`);
    }
    const op = item[method];
    if (!op) {
        if (status !== 405) problem(rec, `${method} is not an operation of ${tpl.t}, yet the answer was ${status}`);
        seen.add(`${method} ${tpl.t} ${status}`);
        continue;
    }
    let resp = op.responses[String(status)] ?? op.responses.default;
    if (!resp) { problem(rec, `status ${status} is not documented for ${op.operationId}`); continue; }
    const respPointer = op.responses[String(status)]?.$ref?.slice(1) ??
        `/paths/${esc(tpl.t)}/${method}/responses/${status}`;
    resp = deref(resp);
    seen.add(`${op.operationId} ${status}`);

    // headers: documented, and their values fit
    const dh = Object.fromEntries(Object.entries(resp.headers ?? {}).map(([k, v]) => [k.toLowerCase(), deref(v)]));
    for (const h of API_HEADERS) {
        if (!(h in headers)) continue;
        if (!dh[h]) { problem(rec, `${status} sent ${h}: ${headers[h]}, which the document does not list for it`); continue; }
        const sch = dh[h].schema;
        if (!sch) continue;
        const v = sch.type === 'integer' ? Number(headers[h]) : headers[h];
        const ok = ajv.validate(sch, v);
        if (!ok) problem(rec, `header ${h}: ${headers[h]} does not fit its schema: ${ajv.errorsText(ajv.errors)}`);
    }

    // body
    if (body.length === 0 || method === 'head') continue;
    const ct = (headers['content-type'] ?? '').split(';')[0].trim().toLowerCase();
    const content = resp.content ?? {};
    const media = Object.keys(content).find((m) => m.toLowerCase() === ct);
    if (!media) { problem(rec, `${status} body of type "${ct}", documented: ${Object.keys(content).join(', ') || 'no body'}`); continue; }
    if (ct !== 'application/json' && ct !== 'application/problem+json') continue; // model/gltf+json is a file
    let json;
    try {
        json = JSON.parse(body.toString('utf8'));
    } catch (e) {
        problem(rec, `${status} ${ct} body is not JSON: ${e.message}`);
        continue;
    }
    const v = validator(`${respPointer}/content/${esc(media)}/schema`);
    if (!v(json))
        problem(rec, `${status} body does not fit the schema: ` +
            v.errors.slice(0, 5).map((e) => `${e.instancePath || '/'} ${e.message}`).join('; '));
    const extra = [];
    undocumented(content[media].schema, json, '', extra);
    if (extra.length) problem(rec, `${status} body has members the schema does not name: ${extra.slice(0, 8).join(', ')}`);
}

console.log(`check_responses: ${exchanges} exchanges, ${seen.size} distinct (operation, status) pairs, ${problems} problems`);
process.exit(problems ? 1 : 0);
