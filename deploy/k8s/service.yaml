# service.yaml - a cluster-internal address for circlemapd (deployment.yaml).
#
# ClusterIP on port 8080, to the container's "http" port. Only pods that
# pass /readyz get traffic, so a full queue or a drain takes the daemon out
# of rotation. Expose it outside the cluster with an Ingress or a
# LoadBalancer of your own (and --token-file, TLS at the ingress).
apiVersion: v1
kind: Service
metadata:
  name: circlemapd
  labels:
    app.kubernetes.io/name: circlemapd
    app.kubernetes.io/component: server
spec:
  type: ClusterIP
  selector:
    app.kubernetes.io/name: circlemapd
  ports:
    - name: http
      port: 8080
      targetPort: http
      protocol: TCP
