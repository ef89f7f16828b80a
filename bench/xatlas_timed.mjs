// xatlas_timed.mjs - gltf-transform's unwrap() (xatlas through watlas) with
// xatlas's chart and pack stages timed apart, for bench/atlas_peers.sh.
//
//   node xatlas_timed.mjs IN.glb OUT.glb [--resolution N] [--padding N]
//
// Run from a folder with @gltf-transform/{core,extensions,functions} and
// watlas installed (bench/atlas_peers.sh uses its xatlas peer copy). The
// same code path as `gltf-transform unwrap --group-by scene`, except that
// Atlas.generate() is replaced by computeCharts() and packCharts() with a
// clock around each (generate() is those two calls). Prints one JSON line
// per atlas on stderr: chart and pack seconds, charts, utilization.
import { NodeIO } from '@gltf-transform/core';
import { ALL_EXTENSIONS } from '@gltf-transform/extensions';
import { unwrap, unpartition } from '@gltf-transform/functions';
import * as watlas from 'watlas';

const argv = process.argv.slice(2);
const files = argv.filter((a, i) => !a.startsWith('--') && !(i > 0 && argv[i - 1].startsWith('--')));
const opt = (name, dflt) => { const i = argv.indexOf(name); return i >= 0 ? Number(argv[i + 1]) : dflt; };
if (files.length !== 2) { console.error('usage: node xatlas_timed.mjs IN.glb OUT.glb [--resolution N] [--padding N]'); process.exit(2); }
const pack = { resolution: opt('--resolution', 1024), padding: opt('--padding', 2) };
const report = [];
const now = () => Number(process.hrtime.bigint()) / 1e9;
const wrapped = {
  Initialize: () => watlas.Initialize(),
  Atlas: class {
    constructor() {
      const a = new watlas.Atlas();
      a.generate = () => {
        const t0 = now();
        a.computeCharts({});
        const t1 = now();
        a.packCharts(pack);
        const t2 = now();
        const util = new Float32Array(Math.max(a.atlasCount, 1));
        if (a.atlasCount > 0) a.getUtilization(util);
        report.push({ chart_s: +(t1 - t0).toFixed(4), pack_s: +(t2 - t1).toFixed(4), charts: a.chartCount,
          atlases: a.atlasCount, utilization: Array.from(util).map((x) => +x.toFixed(4)) });
      };
      return a;
    }
  },
};
const io = new NodeIO().registerExtensions(ALL_EXTENSIONS);
const doc = await io.read(files[0]);
await doc.transform(unwrap({ watlas: wrapped, groupBy: 'scene' }));
await doc.transform(unpartition());
await io.write(files[1], doc);
for (const r of report) console.error(JSON.stringify(r));
