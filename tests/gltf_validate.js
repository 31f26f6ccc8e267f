// Validate glTF/GLB files with the Khronos glTF Validator, all in one node process.
// Usage: node tests/gltf_validate.js VALIDATOR_DIR FILE...
// Prints one JSON line per file: {"file", "errors", "warnings", "vertices", "triangles",
// "messages": [first errors]} (vertices and triangles as the validator counts them).
// External resources (.bin, images) are read relative to the file.
"use strict";
const fs = require("fs");
const path = require("path");
const validator = require(path.resolve(process.argv[2]));

function loader(file) {
  return (uri) => new Promise((resolve, reject) => {
    fs.readFile(path.resolve(path.dirname(file), decodeURIComponent(uri)), (err, data) => {
      if (err) reject(err.toString()); else resolve(new Uint8Array(data));
    });
  });
}

(async () => {
  for (const file of process.argv.slice(3)) {
    try {
      const report = await validator.validateBytes(new Uint8Array(fs.readFileSync(file)), {
        uri: file, externalResourceFunction: loader(file),
      });
      const errors = report.issues.messages.filter((m) => m.severity === 0);
      console.log(JSON.stringify({
        file, errors: report.issues.numErrors, warnings: report.issues.numWarnings,
        vertices: report.info ? report.info.totalVertexCount : null,
        triangles: report.info ? report.info.totalTriangleCount : null,
        messages: errors.slice(0, 5).map((m) => `${m.code} at ${m.pointer}: ${m.message}`),
      }));
    } catch (err) {
      console.log(JSON.stringify({ file, errors: 1, warnings: 0, messages: [`validator failed: ${err}`] }));
    }
  }
})();
