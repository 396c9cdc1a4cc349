// Validates Kubernetes manifests against the API's OpenAPI schemas, offline, with the generated
// validators of the npm package kubernetes-models (one class per apiVersion/kind).
// usage: node tools/validate-manifests/validate.mjs FILE.yaml...   (exit 1 on the first invalid)
import { readFileSync } from "node:fs";
import { parseAllDocuments } from "yaml";

const classes = {
  "v1/Service": ["kubernetes-models/v1/Service", "Service"],
  "v1/ConfigMap": ["kubernetes-models/v1/ConfigMap", "ConfigMap"],
  "v1/Secret": ["kubernetes-models/v1/Secret", "Secret"],
  "apps/v1/StatefulSet": ["kubernetes-models/apps/v1/StatefulSet", "StatefulSet"],
  "apps/v1/Deployment": ["kubernetes-models/apps/v1/Deployment", "Deployment"],
  "networking.k8s.io/v1/NetworkPolicy": [
    "kubernetes-models/networking.k8s.io/v1/NetworkPolicy",
    "NetworkPolicy",
  ],
};

let failed = 0;
for (const file of process.argv.slice(2)) {
  for (const doc of parseAllDocuments(readFileSync(file, "utf8"))) {
    if (doc.errors.length > 0) {
      console.log(`FAIL ${file}: YAML: ${doc.errors[0].message}`);
      failed++;
      continue;
    }
    const object = doc.toJS();
    if (object == null) continue;
    const type = `${object.apiVersion}/${object.kind}`;
    const name = `${file}: ${object.kind} ${object.metadata?.name ?? "?"}`;
    const entry = classes[type];
    if (!entry) {
      console.log(`FAIL ${name}: no schema known for ${type}`);
      failed++;
      continue;
    }
    const module = await import(entry[0]);
    try {
      new module[entry[1]](object).validate();
      console.log(`ok   ${name} validates against ${type}`);
    } catch (e) {
      console.log(`FAIL ${name}: ${e.message}`);
      failed++;
    }
  }
}
process.exit(failed > 0 ? 1 : 0);
