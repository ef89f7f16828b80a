// validate_gltf.mjs - run the Khronos glTF validator (npm gltf-validator)
// on glTF files and fail on any error.
//
// Usage: node validate_gltf.mjs [--expect-errors] FILE...
//
// Why: the daemon writes glTF by editing the uploaded document (TEXCOORD_0
// added, buffers rewritten); the issue asks that every result pass the
// reference validator with no errors, which a project-written check could
// not prove. Each file is validated from its bytes (GLB or JSON, detected by
// the validator); external resources are not loaded but reported as an
// error, because a result must be self-contained (data: URIs or the GLB
// BIN chunk only).
//
// Output: one line per file, "FILE: E errors, W warnings, I infos, H hints",
// then one line per error or warning ("  error CODE at POINTER: message"),
// and at the end a line "validate_gltf: N files, E errors, W warnings
// (warnings: CODE xN, ...) (infos and hints: ...)" that the integration
// test reports. Exit status: 0 when no file
// has an error, 1 when one has, 2 for a usage error or a file the validator
// could not read at all. With --expect-errors the sense is inverted (exit 0
// only if EVERY file has at least one error): the test's negative control,
// which shows that a broken file really fails.
import { readFileSync } from 'node:fs';
import { basename } from 'node:path';
import validator from 'gltf-validator';

const SEVERITY = ['error', 'warning', 'info', 'hint'];

const args = process.argv.slice(2);
const expectErrors = args[0] === '--expect-errors';
const files = expectErrors ? args.slice(1) : args;
if (files.length === 0) {
    console.error('usage: node validate_gltf.mjs [--expect-errors] FILE...');
    process.exit(2);
}

let totalErrors = 0, totalWarnings = 0, filesWithErrors = 0, unreadable = 0;
const warningCodes = new Map(), infoCodes = new Map();
for (const file of files) {
    let bytes;
    try {
        bytes = new Uint8Array(readFileSync(file));
    } catch (e) {
        console.log(`${file}: cannot be read: ${e.message}`);
        unreadable++;
        continue;
    }
    let report;
    try {
        report = await validator.validateBytes(bytes, {
            uri: basename(file),
            maxIssues: 0, // every issue, not the first 100
            writeTimestamp: false,
            // a result must not point outside itself: any external URI fails
            externalResourceFunction: (uri) =>
                Promise.reject(new Error(`external resource "${uri}" in a result that must be self-contained`)),
        });
    } catch (e) {
        // the validator rejects when it cannot even tell GLB from JSON
        console.log(`${file}: the validator could not read it: ${e}`);
        unreadable++;
        continue;
    }
    const is = report.issues;
    console.log(`${file}: ${is.numErrors} errors, ${is.numWarnings} warnings, ${is.numInfos} infos, ${is.numHints} hints`);
    for (const m of is.messages) {
        if (m.severity > 1) { // infos and hints are counted, not listed
            infoCodes.set(m.code, (infoCodes.get(m.code) ?? 0) + 1);
            continue;
        }
        const where = m.pointer ?? (m.offset !== undefined ? `byte ${m.offset}` : '');
        console.log(`  ${SEVERITY[m.severity]} ${m.code}${where ? ` at ${where}` : ''}: ${m.message}`);
        if (m.severity === 1) warningCodes.set(m.code, (warningCodes.get(m.code) ?? 0) + 1);
    }
    totalErrors += is.numErrors;
    totalWarnings += is.numWarnings;
    if (is.numErrors > 0) filesWithErrors++;
}

const list = (m) => [...m].map(([c, n]) => `${c} x${n}`).join(', ');
console.log(`validate_gltf: ${files.length} files, ${totalErrors} errors, ${totalWarnings} warnings` +
            (warningCodes.size ? ` (warnings: ${list(warningCodes)})` : '') +
            (infoCodes.size ? ` (infos and hints: ${list(infoCodes)})` : '') +
            ` [gltf-validator ${validator.version()}]`);
if (unreadable > 0) process.exit(2);
if (expectErrors) process.exit(filesWithErrors === files.length ? 0 : 1);
process.exit(filesWithErrors > 0 ? 1 : 0);
