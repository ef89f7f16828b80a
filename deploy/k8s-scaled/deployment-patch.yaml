# deployment-patch.yaml - the base Deployment made the scaled one: 3
# replicas, RollingUpdate (a new pod may start while an old one drains: they
# share Redis, not a volume), the store in Redis, /data an emptyDir.
#
# A drained pod (SIGTERM) hands its running jobs back to the shared queue,
# where the other replicas take them at once; readiness (/readyz) is 503
# while Redis cannot be written, so the Service sends no job to a pod that
# could not store it.
apiVersion: apps/v1
kind: Deployment
metadata:
  name: circlemapd
spec:
  replicas: 3
  strategy:
    type: RollingUpdate
    rollingUpdate:
      maxUnavailable: 1
      maxSurge: 1
  template:
    spec:
      containers:
        - name: circlemapd
          env:
            - name: CIRCLEMAPD_STORE
              value: redis://redis:6379/0
            - name: CIRCLEMAPD_REDIS_PASSWORD_FILE
              value: /etc/circlemapd/redis/password
            - name: CIRCLEMAPD_LEASE_SECONDS
              value: "15"
          volumeMounts:
            - name: redis-auth
              mountPath: /etc/circlemapd/redis
              readOnly: true
      volumes:
        # the base's PVC out (null deletes the member), an emptyDir in
        - name: data
          persistentVolumeClaim: null
          emptyDir:
            sizeLimit: 2Gi
        - name: redis-auth
          secret:
            secretName: redis-auth
            defaultMode: 0440
