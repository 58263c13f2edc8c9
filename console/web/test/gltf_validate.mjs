// Validates glTF files with the Khronos glTF-Validator (npm gltf-validator): exit 1 when
// any has an error, printing every issue. Usage: node gltf_validate.mjs FILE...
import fs from "node:fs";
import path from "node:path";
import validator from "gltf-validator";

const files = process.argv.slice(2);
if (!files.length) {
  console.error("usage: node gltf_validate.mjs FILE...");
  process.exit(2);
}
let failed = 0;
for (const file of files) {
  const report = await validator.validateBytes(new Uint8Array(fs.readFileSync(file)), {
    uri: path.basename(file),
    externalResourceFunction: (uri) => Promise.resolve(new Uint8Array(fs.readFileSync(path.join(path.dirname(file), uri)))),
  });
  const i = report.issues;
  console.log(`${file}: ${i.numErrors} errors, ${i.numWarnings} warnings, ${i.numInfos} infos, ${i.numHints} hints ` +
              `(glTF-Validator ${report.validatorVersion})`);
  for (const m of i.messages) console.log(`  ${["error", "warning", "info", "hint"][m.severity]} ${m.code} ${m.pointer || ""}: ${m.message}`);
  if (i.numErrors > 0) ++failed;
}
process.exit(failed ? 1 : 0);
