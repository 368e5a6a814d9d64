# A fleet scan as a KubeRay RayJob: the driver (deploy/ray/driver.py) fans `mlcp-audit scan
# --shard I/N` out over the cluster's workers and runs `report` at the end (deploy/README.md).
# The image is deploy/Dockerfile's `ray` target (Ray 2.60.0 with the binary and the driver).
apiVersion: ray.io/v1
kind: RayJob
metadata:
  name: mlcp-audit-fleet-scan
spec:
  shutdownAfterJobFinishes: true
  entrypoint: >-
    python /home/ray/mlcp-audit/driver.py --address auto --binary /usr/local/bin/mlcp-audit
    --inputs s3://fleet-logs/2026-12/ --out s3://fleet-scans/2026-12/
    --logs-per-shard 200 --retries 3 --cpus-per-shard 2
  rayClusterSpec:
    rayVersion: "2.60.0"
    headGroupSpec:
      rayStartParams:
        num-cpus: "0"
      template:
        spec:
          containers:
            - name: ray-head
              image: registry.example.com/mlcp-audit-ray:latest
              envFrom:
                - secretRef:
                    name: mlcp-audit-storage
              resources:
                requests: { cpu: "1", memory: 2Gi }
    workerGroupSpecs:
      - groupName: scan
        replicas: 4
        minReplicas: 1
        maxReplicas: 16
        rayStartParams:
          num-cpus: "2"
        template:
          spec:
            containers:
              - name: ray-worker
                image: registry.example.com/mlcp-audit-ray:latest
                envFrom:
                  - secretRef:
                      name: mlcp-audit-storage
                resources:
                  requests: { cpu: "2", memory: 2Gi }
