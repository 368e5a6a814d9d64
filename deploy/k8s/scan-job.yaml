# A fleet scan as a Kubernetes Indexed Job: pod I of N runs `mlcp-audit scan INPUTS --shard I/N`
# into one object-store prefix, then `mlcp-audit report OUT` reads the N parts (deploy/README.md).
# Set the image, INPUTS, OUT and the credentials secret; keep `completions` and the N of
# `--shard` equal. A pod that fails is retried (backoffLimitPerIndex) and resumes from its
# shard's manifest, skipping the logs it already finished.
apiVersion: batch/v1
kind: Job
metadata:
  name: mlcp-audit-scan
spec:
  completionMode: Indexed
  completions: 8
  parallelism: 8
  backoffLimitPerIndex: 3
  template:
    spec:
      restartPolicy: Never
      securityContext:
        runAsNonRoot: true
        runAsUser: 10001
      containers:
        - name: scan
          image: registry.example.com/mlcp-audit:latest
          # The scan's threads match the CPUs the pod asks for.
          args: ["scan", "$(INPUTS)", "--shard", "$(SHARD_INDEX)/8", "--out", "$(OUT)", "--jobs", "2"]
          env:
            - name: SHARD_INDEX
              valueFrom:
                fieldRef:
                  fieldPath: metadata.annotations['batch.kubernetes.io/job-completion-index']
            - name: INPUTS
              value: s3://fleet-logs/2026-12/
            - name: OUT
              value: s3://fleet-scans/2026-12/
          envFrom:
            - secretRef:
                name: mlcp-audit-storage   # AWS_ACCESS_KEY_ID, AWS_SECRET_ACCESS_KEY, AWS_REGION, …
          resources:
            requests:
              cpu: "2"
              memory: 1Gi
            limits:
              memory: 2Gi
