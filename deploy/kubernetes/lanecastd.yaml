# lanecastd on Kubernetes: a StatefulSet whose pod ordinal N chooses the partition it serves
# (segment-N: road segment N's sources publish there), a headless Service giving each pod a stable
# DNS name for DDS unicast discovery (deploy/cyclonedds/kubernetes.xml), probes on the HTTP
# endpoints, and a model directory the pod can hot-swap: an emptyDir that an init container
# fills with the image's shipped models (models/default.json is served). A new model is a file
# written into it: `kubectl cp new.json lanecastd-0:/models/new.json.tmp` then `kubectl exec
# lanecastd-0 -- mv /models/new.json.tmp /models/new.json` (the newest valid file is served).
# (A ConfigMap holds at most 1 MiB, less than any shipped model, 3.7-4.1 MB.)
#   podman save localhost/lanecast:latest | <load it on the nodes, or push it to your registry
#     and change `image:` below>
#   kubectl create configmap lanecast-cyclonedds --from-file=../cyclonedds/kubernetes.xml
#   kubectl apply -f lanecastd.yaml
apiVersion: v1
kind: Service
metadata:
  name: lanecastd
  labels: {app: lanecastd}
spec:
  clusterIP: None  # headless: lanecastd-N.lanecastd.NAMESPACE.svc
  publishNotReadyAddresses: true  # DDS discovery must work before readiness
  selector: {app: lanecastd}
  ports:
    # Cyclone's unicast ports for domain 0 are 7410 + 2i (discovery) and 7411 + 2i (data) for
    # participant index i (0..59 here, see kubernetes.xml); other domains add 250 * domain. A
    # headless Service needs no port list for pod-to-pod traffic: the NetworkPolicy below opens
    # the whole range. Listed: the first process of each pod, and HTTP.
    - {name: dds-discovery, port: 7410, protocol: UDP}
    - {name: dds-data, port: 7411, protocol: UDP}
    - {name: http, port: 9464, protocol: TCP}
---
apiVersion: apps/v1
kind: StatefulSet
metadata:
  name: lanecastd
  labels: {app: lanecastd}
spec:
  serviceName: lanecastd
  replicas: 3
  # One at a time: Cyclone resolves its peers' names once, at start, and a pod started while an
  # earlier one had no address yet would not find it. Each pod resolves the earlier ones and
  # announces itself to them, which makes it known both ways.
  podManagementPolicy: OrderedReady
  selector:
    matchLabels: {app: lanecastd}
  template:
    metadata:
      labels: {app: lanecastd, lanecast-dds: "true"}
    spec:
      # The "restricted" Pod Security level: non-root, no privilege escalation, no capabilities,
      # the runtime's default seccomp profile.
      securityContext:
        runAsNonRoot: true
        runAsUser: 10001
        runAsGroup: 10001
        fsGroup: 10001
        seccompProfile: {type: RuntimeDefault}
      initContainers:
        - name: models
          image: localhost/lanecast:latest
          imagePullPolicy: IfNotPresent
          command: ["/bin/sh", "-c", "cp /models/*.json /served-models/"]
          securityContext: &restricted
            allowPrivilegeEscalation: false
            readOnlyRootFilesystem: true
            capabilities: {drop: [ALL]}
          volumeMounts:
            - {name: models, mountPath: /served-models}
      containers:
        - name: lanecastd
          image: localhost/lanecast:latest
          imagePullPolicy: IfNotPresent
          securityContext: *restricted
          # The pod ordinal (the hostname's suffix) chooses the partition.
          command: ["/bin/sh", "-c"]
          args:
            - exec /usr/local/bin/lanecastd --model /models --instance "$HOSTNAME"
              --partition "segment-${HOSTNAME##*-}" --http.address=0.0.0.0 --log.json=true
          env:
            - name: POD_NAMESPACE
              valueFrom: {fieldRef: {fieldPath: metadata.namespace}}
            - name: CYCLONEDDS_URI
              value: file:///etc/lanecast/cyclonedds-k8s/kubernetes.xml
            # A worker per CPU of the limit: by default lanecastd counts the CPUs it may run on,
            # the node's, and more workers than the quota would be throttled.
            - name: LANECAST_SERVICE_WORKERS
              valueFrom: {resourceFieldRef: {resource: limits.cpu, divisor: "1"}}
          ports:
            - {name: http, containerPort: 9464, protocol: TCP}
            - {name: dds-discovery, containerPort: 7410, protocol: UDP}
            - {name: dds-data, containerPort: 7411, protocol: UDP}
          # Sized from the load tests (bench/README.md): at 2,000 vehicles at 25 Hz (~52,600
          # predictions/s) lanecastd used ~0.8 of a core on the INT8 path of models/cacc.json
          # (--service.precision=int8); the default model serves on the FP32 path, about twice the
          # inference. Requests equal to limits in whole CPUs: the Guaranteed class, and with the
          # kubelet's static CPU manager policy, cores of its own (--service.ingest_cpus and
          # --service.worker_cpus then place the threads on them by position). Memory: the image
          # runs the fixed Cyclone 0.10.5, with which the resident set stayed within 35-41 MiB
          # over an hour of 2,000 vehicles and 3.9 million distinct ids.
          resources:
            requests: {cpu: "2", memory: 256Mi}
            limits: {cpu: "2", memory: 256Mi}
          livenessProbe:
            httpGet: {path: /healthz, port: http}
            periodSeconds: 10
            failureThreshold: 3
          readinessProbe:
            httpGet: {path: /readyz, port: http}
            periodSeconds: 5
          volumeMounts:
            - {name: models, mountPath: /models}
            - {name: cyclonedds, mountPath: /etc/lanecast/cyclonedds-k8s, readOnly: true}
      volumes:
        - name: models
          emptyDir: {sizeLimit: 256Mi}
        - name: cyclonedds
          configMap: {name: lanecast-cyclonedds}
---
# DDS between lanecast's pods (service replicas and clients labelled lanecast-dds): UDP 7400-7530
# covers domain 0's discovery and data ports for participant indexes 0..59.
apiVersion: networking.k8s.io/v1
kind: NetworkPolicy
metadata:
  name: lanecast-dds
spec:
  podSelector:
    matchLabels: {lanecast-dds: "true"}
  policyTypes: [Ingress]
  ingress:
    - from:
        - podSelector:
            matchLabels: {lanecast-dds: "true"}
      ports:
        - {protocol: UDP, port: 7400, endPort: 7530}
    - ports:
        - {protocol: TCP, port: 9464}
