// Validate a glTF/GLB file with the Khronos glTF validator; print its report as JSON.
// usage: NODE_PATH=<folder with node_modules> node validate_gltf.js FILE
const fs = require("fs");
const path = require("path");
const validator = require("gltf-validator");
const file = process.argv[2];
const data = new Uint8Array(fs.readFileSync(file));
validator.validateBytes(data, { uri: path.basename(file), maxIssues: 100 })
  .then((report) => { process.stdout.write(JSON.stringify(report)); })
  .catch((err) => { process.stderr.write(String(err)); process.exit(1); });
