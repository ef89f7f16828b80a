# redis.yaml - one Redis for the circlemapd replicas: a StatefulSet of one
# pod with its append-only file on a PersistentVolumeClaim, so every job
# answered 202 survives a restart of Redis (appendonly yes, appendfsync
# always: docs/scale-out.md says what everysec or no persistence lose), and
# maxmemory-policy noeviction (an evicting policy would delete jobs; at
# its maxmemory Redis refuses writes, which circlemapd answers with 503
# store_unavailable). The password comes from the Secret redis-auth
# (kustomization.yaml says how to make it). One replica: Redis Sentinel or
# a managed Redis for failover is outside these manifests.
apiVersion: v1
kind: Service
metadata:
  name: redis
  labels:
    app.kubernetes.io/name: redis
    app.kubernetes.io/part-of: circlemapd
spec:
  selector:
    app.kubernetes.io/name: redis
  ports:
    - name: redis
      port: 6379
      targetPort: redis
---
apiVersion: apps/v1
kind: StatefulSet
metadata:
  name: redis
  labels:
    app.kubernetes.io/name: redis
    app.kubernetes.io/part-of: circlemapd
spec:
  serviceName: redis
  replicas: 1
  selector:
    matchLabels:
      app.kubernetes.io/name: redis
  template:
    metadata:
      labels:
        app.kubernetes.io/name: redis
        app.kubernetes.io/part-of: circlemapd
    spec:
      automountServiceAccountToken: false
      securityContext:
        runAsNonRoot: true
        runAsUser: 999
        runAsGroup: 999
        fsGroup: 999
        seccompProfile:
          type: RuntimeDefault
      containers:
        - name: redis
          image: redis:7.0
          command: ["sh", "-c"]
          # the password from the Secret's file, not the command line
          args:
            - >-
              exec redis-server --port 6379 --dir /data --appendonly yes --appendfsync always
              --save '' --maxmemory 3gb --maxmemory-policy noeviction
              --requirepass "$(cat /etc/redis-auth/password)"
          ports:
            - name: redis
              containerPort: 6379
          readinessProbe:
            exec:
              command: ["sh", "-c", "REDISCLI_AUTH=\"$(cat /etc/redis-auth/password)\" redis-cli ping | grep -q PONG"]
            periodSeconds: 5
          livenessProbe:
            tcpSocket:
              port: redis
            periodSeconds: 10
          resources:
            requests:
              cpu: 250m
              memory: 512Mi
            limits:
              memory: 4Gi
          securityContext:
            allowPrivilegeEscalation: false
            readOnlyRootFilesystem: true
            capabilities:
              drop: ["ALL"]
          volumeMounts:
            - name: redis-data
              mountPath: /data
            - name: redis-auth
              mountPath: /etc/redis-auth
              readOnly: true
      volumes:
        - name: redis-auth
          secret:
            secretName: redis-auth
            defaultMode: 0440
  volumeClaimTemplates:
    - metadata:
        name: redis-data
      spec:
        accessModes: ["ReadWriteOnce"]
        resources:
          requests:
            storage: 20Gi
