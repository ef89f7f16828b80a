# deployment.yaml - circlemapd, the circlemap HTTP job service, on Kubernetes.
#
# One pod running the image built from the repository's Dockerfile, its job
# store on the PersistentVolumeClaim of pvc.yaml mounted at /data, reached
# through service.yaml. The container runs as uid/gid 10001 (the image's
# "circlemap" user) on a read-only root file system; /data is the only
# place it writes.
#
# Probes: liveness on /healthz (200 while the process serves HTTP), readiness
# on /readyz (503 while the queue is full, the store cannot be written, or
# during the SIGTERM drain, so the Service stops sending new jobs), and a
# startup probe that gives the recovery of the stored jobs at start-up time
# before liveness counts.
#
# Sizing: a job's peak memory grows with its triangles (about 1.5 KiB each
# with the natural boundary, up to about 4 KiB with a prescribed one; the
# README's "Memory budget" has the model and its measurements). circlemapd
# follows the memory limit below by itself: --max-memory
# (CIRCLEMAPD_MAX_MEMORY) is not set, so it defaults to the container's
# cgroup limit (4Gi) less 256 MiB for the daemon, 3.75 GiB that the
# estimates of the jobs running at once must fit in. Jobs that do not fit
# beside the running ones wait (their status says waiting_for "memory"),
# and one that alone needs more than the budget is refused with 422
# too_large, instead of the kernel killing the pod and every job in it.
# So raising or lowering limits.memory is all it takes; CIRCLEMAPD_WORKERS
# (from the CPU limit) only caps how many run at once when they fit.
apiVersion: apps/v1
kind: Deployment
metadata:
  name: circlemapd
  labels:
    app.kubernetes.io/name: circlemapd
    app.kubernetes.io/component: server
spec:
  # Exactly one replica: the job store is a local directory with a single
  # writer (circlemapd flock()s it, and a second daemon on the same volume
  # refuses to start), and jobs live in that one directory. Scaling out
  # waits for the shared store backend; until then more replicas would
  # either fail to start or each see only their own jobs.
  replicas: 1
  # Recreate, not RollingUpdate: a new pod must not start while the old one
  # still holds the volume and its lock. The old pod drains first (below).
  strategy:
    type: Recreate
  selector:
    matchLabels:
      app.kubernetes.io/name: circlemapd
  template:
    metadata:
      labels:
        app.kubernetes.io/name: circlemapd
        app.kubernetes.io/component: server
    spec:
      # SIGTERM drains: no new jobs, running ones get --drain-seconds (30)
      # to finish and are re-queued on disk otherwise. 45 s leaves the
      # drain and the listener's shutdown room before the kubelet kills.
      terminationGracePeriodSeconds: 45
      # The Service is named circlemapd, so service links would inject
      # CIRCLEMAPD_PORT=tcp://... style variables into the daemon's
      # CIRCLEMAPD_* namespace; nothing here needs them.
      enableServiceLinks: false
      automountServiceAccountToken: false
      securityContext:
        runAsNonRoot: true
        runAsUser: 10001
        runAsGroup: 10001
        # the volume's files belong to the daemon's group
        fsGroup: 10001
        fsGroupChangePolicy: OnRootMismatch
        seccompProfile:
          type: RuntimeDefault
      containers:
        - name: circlemapd
          # Built with `docker build -t circlemapd:0.1.0 .`; push it to your
          # registry and set the name in kustomization.yaml (images:).
          image: circlemapd:0.1.0
          imagePullPolicy: IfNotPresent
          command: ["circlemapd"]
          args:
            - --listen
            - 0.0.0.0:8080
            - --data-dir
            - /data
            - --drain-seconds
            - "30"
          env:
            # circlemapd's default is the cores it sees, which in a
            # container are the node's, not the pod's; take the CPU limit.
            - name: CIRCLEMAPD_WORKERS
              valueFrom:
                resourceFieldRef:
                  resource: limits.cpu
                  divisor: "1"
            - name: CIRCLEMAPD_MAX_FACES
              value: "1000000"
            - name: CIRCLEMAPD_MAX_UPLOAD
              value: 128M
            # CIRCLEMAPD_MAX_MEMORY is left out on purpose: its default is
            # limits.memory below, less 256 MiB (see Sizing above).
          ports:
            - name: http
              containerPort: 8080
              protocol: TCP
          startupProbe:
            httpGet:
              path: /healthz
              port: http
            periodSeconds: 2
            failureThreshold: 60
          livenessProbe:
            httpGet:
              path: /healthz
              port: http
            periodSeconds: 10
            timeoutSeconds: 3
            failureThreshold: 3
          readinessProbe:
            httpGet:
              path: /readyz
              port: http
            periodSeconds: 5
            timeoutSeconds: 3
            failureThreshold: 2
          resources:
            requests:
              cpu: 500m
              memory: 512Mi
            limits:
              cpu: "2"
              memory: 4Gi
          securityContext:
            allowPrivilegeEscalation: false
            readOnlyRootFilesystem: true
            runAsNonRoot: true
            capabilities:
              drop: ["ALL"]
          volumeMounts:
            - name: data
              mountPath: /data
      volumes:
        - name: data
          persistentVolumeClaim:
            claimName: circlemapd-data
