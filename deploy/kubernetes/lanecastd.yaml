# lanecastd on Kubernetes: a StatefulSet whose pod ordinal N chooses the partition it serves
# (segment-N: road segment N's sources publish there), a headless Service giving each pod a stable
# DNS name for DDS unicast discovery (deploy/cyclonedds/kubernetes.xml), probes on the HTTP
# endpoints, and the model directory from a ConfigMap, hot-swapped when the ConfigMap changes
# (the kubelet swaps the mounted "..data" link; lanecastd's inotify watch sees it).
#
# A ConfigMap holds at most 1 MiB: models up to ~64 LSTM units fit (`lanecast train --units 64`);
# the shipped 128-unit models (3.7-3.9 MB) do not: mount them from the image's /models or a volume
# instead (replace the model volume below).
#   kubectl create configmap lanecast-model --from-file=model.json=MODEL.json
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
  podManagementPolicy: Parallel
  selector:
    matchLabels: {app: lanecastd}
  template:
    metadata:
      labels: {app: lanecastd, lanecast-dds: "true"}
    spec:
      securityContext:
        runAsNonRoot: true
        runAsUser: 10001
      containers:
        - name: lanecastd
          image: lanecast:latest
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
          ports:
            - {name: http, containerPort: 9464, protocol: TCP}
            - {name: dds-discovery, containerPort: 7410, protocol: UDP}
            - {name: dds-data, containerPort: 7411, protocol: UDP}
          # Sized from the load test (bench/README.md): at 2,000 vehicles at 25 Hz (~52,600
          # predictions/s) lanecastd used ~0.8 of a core on its INT8 path (--service.precision=int8),
          # ~0.64 kept on a core of its own. With requests equal to limits in whole CPUs, the
          # kubelet's static CPU manager policy gives the pod exclusive cores; with a limit alone,
          # set --service.workers to it (the default counts the CPUs of the affinity mask).
          # With exclusive cores, --service.ingest_cpus and --service.worker_cpus place the
          # ingestion and the workers on them by position (0: the pod's first CPU).
          # The memory limit also bounds the growth per distinct vehicle id (0.8-1.5 KB each with
          # Cyclone DDS 0.10.2, docs/service.md "Memory and vehicle ids"): the pod restarts on it.
          resources:
            requests: {cpu: "1", memory: 256Mi}
            limits: {cpu: "2", memory: 512Mi}
          livenessProbe:
            httpGet: {path: /healthz, port: http}
            periodSeconds: 10
            failureThreshold: 3
          readinessProbe:
            httpGet: {path: /readyz, port: http}
            periodSeconds: 5
          volumeMounts:
            - {name: model, mountPath: /models, readOnly: true}
            - {name: cyclonedds, mountPath: /etc/lanecast/cyclonedds-k8s, readOnly: true}
      volumes:
        - name: model
          configMap: {name: lanecast-model}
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
