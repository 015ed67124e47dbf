apiVersion: v1
kind: Service
metadata:
  name: uavplan
  labels:
    app.kubernetes.io/name: uavplan
    app.kubernetes.io/component: api
spec:
  type: ClusterIP
  selector:
    app.kubernetes.io/name: uavplan
  ports:
    - name: http
      port: 80
      targetPort: http
      protocol: TCP
