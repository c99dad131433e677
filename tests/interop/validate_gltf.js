// Validate one glTF/GLB file with the Khronos glTF-Validator (npm gltf-validator).
// usage: node validate_gltf.js VALIDATOR_DIR FILE  -> the JSON report on stdout.
// External buffers and images are read relative to FILE.
const path = require("path");
const fs = require("fs");
const validator = require(path.join(process.argv[2], "node_modules", "gltf-validator"));
const file = process.argv[3];
const folder = path.dirname(file);
validator.validateBytes(new Uint8Array(fs.readFileSync(file)), {
  uri: path.basename(file),
  maxIssues: 200,
  externalResourceFunction: (uri) => new Promise((resolve, reject) => {
    fs.readFile(path.resolve(folder, decodeURIComponent(uri)), (err, data) => {
      if (err) { reject(err.toString()); } else { resolve(new Uint8Array(data)); }
    });
  }),
}).then((report) => {
  process.stdout.write(JSON.stringify(report));
}).catch((err) => {
  process.stderr.write(String(err) + "\n");
  process.exit(1);
});
