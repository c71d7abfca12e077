#!/bin/sh
# The export module's bed.glb against the Khronos glTF validator (npm: gltf-validator,
# installed once into POWDERBED_NPM_DIR, default ~/.cache/powderbed-npm): no error, no
# warning, and one node per sphere of the particle list (bed_particles.csv) under the
# root. Skipped (77) where node or npm is missing or the package cannot be installed.
# usage: gltf_validate.sh POWDERBED_BINARY SOURCE_DIR
set -eu
bin=$1
src=$2
npm_dir=${POWDERBED_NPM_DIR:-${HOME:-/tmp}/.cache/powderbed-npm}
if ! command -v node >/dev/null || ! command -v npm >/dev/null; then
  echo "SKIP: no node/npm (apt-get install nodejs npm)"; exit 77
fi
if [ ! -d "$npm_dir/node_modules/gltf-validator" ]; then
  mkdir -p "$npm_dir"
  if ! (cd "$npm_dir" && timeout 300 npm install --silent --no-audit --no-fund \
          gltf-validator@2.0.0-dev.3.10 >/dev/null 2>&1); then
    echo "SKIP: npm could not install gltf-validator into $npm_dir"; exit 77
  fi
fi
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
"$bin" run "$src/tests/data/post_processing.yaml" --out "$work/run" --log-level warn
spheres=$(($(wc -l < "$work/run/export/bed_particles.csv") - 1))
NODE_PATH="$npm_dir/node_modules" node - "$work/run/export/bed.glb" "$spheres" <<'JS'
const fs = require('fs');
const validator = require('gltf-validator');
const [file, spheres] = [process.argv[2], Number(process.argv[3])];
const bytes = new Uint8Array(fs.readFileSync(file));
validator.validateBytes(bytes).then((r) => {
  const i = r.issues;
  const json = JSON.parse(Buffer.from(bytes.slice(20, 20 + new DataView(bytes.buffer).getUint32(12, true))).toString());
  const children = json.nodes[0].children.length;
  console.log(`${file}: ${i.numErrors} errors, ${i.numWarnings} warnings, ${i.numInfos} infos; ` +
              `${children} sphere nodes for ${spheres} spheres`);
  for (const m of i.messages) console.log(`  ${m.severity === 0 ? 'error' : 'note'} ${m.code} ${m.pointer}: ${m.message}`);
  process.exit(i.numErrors === 0 && i.numWarnings === 0 && children === spheres && spheres > 0 ? 0 : 1);
}).catch((e) => { console.log(`the validator failed: ${e}`); process.exit(1); });
JS
