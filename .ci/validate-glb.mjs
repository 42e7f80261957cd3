// Validates .glb files with the Khronos glTF validator; exits 1 on any error.
// Usage: node .ci/validate-glb.mjs FILE.glb [...]
import { readFileSync } from "node:fs";
import { createRequire } from "node:module";
const require = createRequire(import.meta.url);
const validator = require("gltf-validator");

let failed = 0;
for (const file of process.argv.slice(2)) {
  const report = await validator.validateBytes(new Uint8Array(readFileSync(file)));
  const { numErrors, numWarnings } = report.issues;
  console.log(`${file}: ${numErrors} errors, ${numWarnings} warnings`);
  for (const m of report.issues.messages.filter((m) => m.severity === 0)) {
    console.log(`  ${m.code} ${m.pointer ?? ""}: ${m.message}`);
  }
  if (numErrors > 0) failed++;
}
process.exit(failed ? 1 : 0);
